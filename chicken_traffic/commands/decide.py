"""``chicken-traffic decide``: one decision from positions on the command line, as JSON."""

from __future__ import annotations

import argparse
import json

from chicken_traffic.settings import parse_setting
from chicken_traffic.controller import ChickenController, ControllerConfig
from chicken_traffic.errors import ChickenInputError


def _point(text: str) -> tuple[float, float]:
    try:
        x, y = (float(part) for part in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a point X,Y in metres, got {text!r}") from None
    return x, y


def register(subparsers: argparse._SubParsersAction) -> None:
    settings = ", ".join(ControllerConfig.__dataclass_fields__)
    parser = subparsers.add_parser(
        "decide",
        help="decide FAST or SLOW for one vehicle and one pedestrian; prints JSON",
        description="Example: chicken-traffic decide --vehicle 0,0 --path 0,0 10,0 --pedestrian 2,-4 --velocity 0,0.4",
    )
    parser.add_argument("--vehicle", type=_point, required=True, metavar="X,Y", help="vehicle position (m)")
    parser.add_argument("--path", type=_point, nargs="+", required=True, metavar="X,Y", help="the vehicle's planned path, 2 or more points (m)")
    parser.add_argument("--pedestrian", type=_point, required=True, metavar="X,Y", help="pedestrian position (m)")
    parser.add_argument("--velocity", type=_point, required=True, metavar="VX,VY", help="pedestrian velocity (m/s)")
    parser.add_argument("--u-crash", type=float, default=100.0, help="the vehicle's crash penalty in seconds (default 100)")
    parser.add_argument("--pedestrian-u-crash", type=float, help="the pedestrian's penalty (default: the vehicle's)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the action draw (default 0)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help=f"any other controller setting, e.g. pass_time=0.5; one of: {settings}")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    settings = dict(parse_setting(text) for text in args.set)
    for key in ("u_crash", "pedestrian_u_crash", "seed"):
        if key in settings:
            raise ChickenInputError(f"set {key} with its own option --{key.replace('_', '-')}, not --set")
    controller = ChickenController(u_crash=args.u_crash, pedestrian_u_crash=args.pedestrian_u_crash, seed=args.seed, **settings)
    decision = controller.decide(args.vehicle, args.path, args.pedestrian, args.velocity)
    print(json.dumps(decision.to_dict(), indent=2))
    return 0
