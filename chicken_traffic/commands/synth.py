"""``chicken-traffic synth``: the paper's experiment in simulation, written as fit-ready observations."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from chicken_traffic.settings import parse_setting
from chicken_traffic.errors import ChickenInputError


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "synth",
        help="simulate the paper's experiment: subjects playing the model against the pod",
        description="Subjects with crash penalty --u-crash cross 20 times in front of a vehicle with its own penalty "
        "(100 s as on the pod), with the experiment's layout, speeds, boxes and the experimenter's feedback (vehicle "
        "starts closer after a pedestrian win, further after a loss). Writes the observation rows the fit reads and "
        "OUT.summary.json with the share of interesting states and the pedestrian win rate.",
    )
    parser.add_argument("--u-crash", type=float, default=3.0, metavar="SECONDS", help="the pedestrians' penalty (default 3)")
    parser.add_argument("--u-crash-sigma", type=float, default=0.0, metavar="SIGMA",
                        help="> 0: subjects differ, each drawing its own penalty once from a lognormal with median --u-crash "
                        "and this sigma of the natural log (default 0: all --u-crash)")
    parser.add_argument("--vehicle-u-crash", type=float, default=100.0, metavar="SECONDS", help="the vehicle's penalty (default 100)")
    parser.add_argument("--subjects", type=int, default=27, help="number of subjects (default 27)")
    parser.add_argument("--crossings", type=int, default=20, help="crossings per subject (default 20)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--safety", choices=("envelope", "none"), default="none",
                        help="none (default): the pure model, as the paper's data; envelope: the safety envelope beneath "
                        "the pod's game plays the dead-man's handle, its stop aborts a crossing (a pedestrian loss)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="any other experiment setting (chicken_traffic.experiment.default_config), e.g. speed_noise=0")
    parser.add_argument("--out", type=Path, required=True, help="observation file, .csv or .parquet")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from chicken_traffic import experiment
    from chicken_traffic.fit.report import json_value

    if args.out.suffix.lower() not in (".csv", ".parquet"):
        raise ChickenInputError(f"--out {args.out} must end in .csv or .parquet")
    config = {"u_crash": args.u_crash, "u_crash_sigma": args.u_crash_sigma, "vehicle_u_crash": args.vehicle_u_crash, "subjects": args.subjects,
              "crossings": args.crossings, "seed": args.seed, "safety": args.safety}
    for text in args.set:
        key, value = parse_setting(text)
        if isinstance(value, str):  # every experiment setting is a number, a pair or a flag
            raise ChickenInputError(f"--set {key}: {value!r} is not a number, list or true/false")
        config[key] = tuple(value) if isinstance(value, list) else value
    crossings, complete = [], True
    simulation = experiment.simulate(config)  # validates the settings before anything runs
    subjects = config["subjects"]
    # each step plays one crossing of every subject: the bar counts the subjects' crossings, 540 for the paper's 27 x 20
    bar = _progress_bar(subjects * config["crossings"])
    try:
        for crossing in simulation:
            crossings.append(crossing)
            bar.update(subjects)
    except KeyboardInterrupt:
        complete = False
    finally:
        bar.close()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    experiment.write_observations(experiment.collect_rows(crossings), args.out)
    summary = experiment.summarise(crossings, config, complete)
    summary_path = args.out.with_suffix(".summary.json")
    summary_path.write_text(json.dumps(summary, indent=2, default=json_value) + "\n")  # numpy scalars as their values
    if complete:
        print(experiment.summary_text(summary))
    else:
        print(f"interrupted after {len(crossings) * subjects} crossings ({len(crossings)} of each of the {subjects} subjects): "
              "wrote what was played (incomplete)", file=sys.stderr)
    print(args.out)
    print(summary_path)
    return 0 if complete else 130


class _NoBar:
    """What :func:`_progress_bar` gives without tqdm: updates that show nothing."""

    def update(self, count: int) -> None:
        pass

    def close(self) -> None:
        pass


def _progress_bar(total: int):
    """A tqdm bar over ``total`` crossings on stderr; one that shows nothing when tqdm is not installed."""
    try:
        from tqdm import tqdm
    except ImportError:
        return _NoBar()
    return tqdm(total=total, desc="crossings", unit="crossing", file=sys.stderr, leave=False)
