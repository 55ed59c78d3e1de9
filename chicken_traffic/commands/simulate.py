"""``chicken-traffic simulate``: one SUMO run of a scenario with a vehicle and a pedestrian policy."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from chicken_traffic.errors import ChickenInputError
from chicken_traffic.sumo.scenario import PEDESTRIAN_POLICIES, VEHICLE_POLICIES

EXIT_INTERRUPTED = 130
"""Ctrl-C or SIGTERM (a scheduler's kill) stopped the run: the outputs so far are written, marked incomplete."""

SUMMARY_KEYS = ["sim_seconds", "wall_seconds", "vehicles_completed", "vehicles_unfinished", "vehicles_undeparted",
                "pedestrians_completed", "pedestrians_unfinished", "vehicle_mean_delay_s", "pedestrian_mean_delay_s",
                "pedestrian_mean_waiting_s", "interactions", "games_played", "near_misses", "collisions", "collisions_sumo",
                "collisions_sumo_moving", "collisions_vehicle_at_fault"]
"""What the terminal shows of a run's summary: both sides' delays, and the contacts by SUMO's own output."""


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "simulate",
        help="run a SUMO crosswalk scenario with Chicken (or baseline) vehicles and pedestrians",
        description="Run a scenario (scenarios/*.toml) in SUMO through libsumo. Writes decisions.csv (unless --no-decisions), "
        "interactions.csv, agents.csv, tripinfo.xml, collisions.xml and summary.json to --out.",
    )
    parser.add_argument("scenario", type=Path, help="scenario TOML file, e.g. scenarios/crosswalk.toml")
    parser.add_argument("--policy", choices=VEHICLE_POLICIES, help="vehicle policy (default: the scenario's)")
    parser.add_argument("--pedestrians", choices=PEDESTRIAN_POLICIES, help="pedestrian policy (default: the scenario's)")
    parser.add_argument("--seed", type=int, help="seed of demand and decisions (default: the scenario's)")
    parser.add_argument("--duration", type=float, metavar="SECONDS", help="simulated seconds (default: the scenario's)")
    parser.add_argument("--out", type=Path, help="output directory (default results/sumo/SCENARIO-POLICY-PEDESTRIANS-SEED); "
                        "one that holds files already is refused unless --overwrite")
    parser.add_argument("--overwrite", action="store_true", help="replace the outputs of an earlier run in --out")
    parser.add_argument("--decisions", action=argparse.BooleanOptionalAction, default=True,
                        help="write decisions.csv, a row per live pair per decision step (default: yes)")
    parser.add_argument("--gui", action="store_true", help="watch it in sumo-gui (through TraCI)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from chicken_traffic.sumo.scenario import load_scenario
    from chicken_traffic.sumo.sweep import sigterm_as_interrupt

    scenario = load_scenario(args.scenario)
    overrides = {key: value for key, value in (("seed", args.seed), ("duration_s", args.duration)) if value is not None}
    scenario = scenario.with_overrides(**overrides) if overrides else scenario
    policy = args.policy or scenario["policy"]
    pedestrians = args.pedestrians or scenario["pedestrians"]["policy"]
    out = args.out or Path("results/sumo") / f"{scenario.name}-{policy}-{pedestrians}-{scenario['seed']}"
    if out.exists() and not out.is_dir():
        raise ChickenInputError(f"--out {out} is a file; give a directory")
    if out.is_dir() and any(out.iterdir()):
        if not args.overwrite:
            raise ChickenInputError(f"--out {out} holds files already (an earlier run?); give --overwrite to replace them, "
                                    "or another --out")
        (out / "summary.json").unlink(missing_ok=True)  # an interrupted set-up must not leave the earlier run's summary
    with sigterm_as_interrupt():
        try:
            from chicken_traffic.sumo.runner import simulate

            summary = simulate(scenario, policy, pedestrians, out, gui=args.gui, progress=not args.quiet, decisions=args.decisions)
        except KeyboardInterrupt:  # while the net and its conflicts were read (the run's own set-up ends in a summary)
            print(f"chicken-traffic simulate: interrupted before {out / 'summary.json'} was written", file=sys.stderr)
            return EXIT_INTERRUPTED
    print(f"{scenario.name}: vehicles {policy}, pedestrians {pedestrians}, seed {scenario['seed']}"
          + ("" if summary["complete"] else "  (INCOMPLETE: interrupted)"))
    for key in SUMMARY_KEYS:
        print(f"  {key:24s} {summary[key]}")
    print(out / "summary.json")
    return 0 if summary["complete"] else EXIT_INTERRUPTED
