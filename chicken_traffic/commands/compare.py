"""``chicken-traffic compare``: a scenario under several policies, pedestrian demands and seeds."""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from chicken_traffic.commands.simulate import EXIT_INTERRUPTED
from chicken_traffic.errors import ChickenInputError
from chicken_traffic.sumo.scenario import PEDESTRIAN_POLICIES, VEHICLE_POLICIES


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "compare",
        help="compare vehicle and pedestrian policies on a SUMO scenario: a table and plots",
        description="Run every combination of --policies, --pedestrians, --pedestrian-demand and --seeds; "
        "print the means over seeds and write comparison.csv, comparison.{png,svg}, vehicle_delay.{png,svg} "
        "and each run's outputs (runs/) to --out.",
    )
    parser.add_argument("scenario", type=Path, help="scenario TOML file, e.g. scenarios/crosswalk.toml")
    parser.add_argument("--policies", nargs="+", choices=VEHICLE_POLICIES, default=list(VEHICLE_POLICIES), metavar="POLICY",
                        help=f"vehicle policies (default: all of {', '.join(VEHICLE_POLICIES)})")
    parser.add_argument("--pedestrians", nargs="+", choices=PEDESTRIAN_POLICIES, metavar="POLICY",
                        help=f"pedestrian policies, of {', '.join(PEDESTRIAN_POLICIES)} (default: the scenario's)")
    parser.add_argument("--seeds", nargs="+", type=int, default=[0], help="seeds (default 0)")
    parser.add_argument("--pedestrian-demand", nargs="+", type=float, metavar="PER_HOUR",
                        help="pedestrian demands to sweep, per hour (per route for route demand; default: the scenario's)")
    parser.add_argument("--duration", type=float, metavar="SECONDS", help="simulated seconds per run (default: the scenario's)")
    parser.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1), help="parallel runs (default: up to 2)")
    parser.add_argument("--dask", metavar="ADDRESS",
                        help="run on a Dask cluster: a scheduler address (tcp://host:8786; workers with one thread each "
                        "and --out on a shared file system) or 'local' (a LocalCluster of --jobs workers on this machine)")
    parser.add_argument("--out", type=Path, default=Path("results/compare"), help="output directory (default results/compare)")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from chicken_traffic.sumo import study
    from chicken_traffic.sumo.scenario import load_scenario

    if any(seed < 0 for seed in args.seeds):
        raise ChickenInputError(f"--seeds must be non-negative integers, got {args.seeds}")
    if args.jobs < 1:
        raise ChickenInputError(f"--jobs must be at least 1, got {args.jobs}")
    scenario = load_scenario(args.scenario)
    if args.duration is not None:
        scenario = scenario.with_overrides(duration_s=args.duration)
    demands = args.pedestrian_demand or [scenario["pedestrians"]["per_hour"]]
    for demand in demands:  # validated once here rather than in every worker
        scenario.with_overrides(**{"pedestrians.per_hour": demand})
    pedestrians = args.pedestrians or [scenario["pedestrians"]["policy"]]
    args.out.mkdir(parents=True, exist_ok=True)
    summaries, complete = study.run_matrix(scenario, args.policies, pedestrians, args.seeds, demands, args.out,
                                           jobs=args.jobs, progress=not args.quiet, dask=args.dask)
    rows = study.aggregate(summaries)
    study.write_table(rows, args.out / "comparison.csv")
    (args.out / "summaries.json").write_text(json.dumps({"complete": complete, "runs": summaries}, indent=2) + "\n")
    print(study.format_table(rows))
    if rows:
        from chicken_traffic.sumo.plots import plot_comparison

        for path in plot_comparison(rows, args.out, scenario.name):
            print(path)
    print(args.out / "comparison.csv" if complete else f"{args.out / 'comparison.csv'} (INCOMPLETE: interrupted)")
    return 0 if complete else EXIT_INTERRUPTED
