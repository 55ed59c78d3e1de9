"""``chicken-traffic compare``: a scenario under several policies, pedestrian demands and seeds.

A thin front of ``sweep``: its flags make the same spec a sweep file would, and the same machinery
runs it (resumable, the same outputs).
"""

from __future__ import annotations

import argparse
from pathlib import Path

from chicken_traffic.commands.sweep import add_execution_arguments, run_study
from chicken_traffic.sumo.scenario import PEDESTRIAN_POLICIES, VEHICLE_POLICIES


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "compare",
        help="compare vehicle and pedestrian policies on a SUMO scenario: a table and plots",
        description="Run every combination of --policies, --pedestrians, --pedestrian-demand and --seeds (rerunning "
        "skips finished runs); print the means over seeds with their 95% intervals and write comparison.csv, "
        "results.parquet, pareto, comparison and vehicle_delay figures (PNG, SVG), report.md and each run's "
        "outputs (runs/) to --out.",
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
    parser.add_argument("--decisions", action="store_true", help="write each run's per-step decisions.csv (large)")
    add_execution_arguments(parser, Path("results/compare"))
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from chicken_traffic.sumo.scenario import load_scenario
    from chicken_traffic.sumo.sweep import make_spec

    scenario = load_scenario(args.scenario)
    if args.duration is not None:
        scenario = scenario.with_overrides(duration_s=args.duration)
    spec = make_spec(scenario, args.policies, args.pedestrians, args.pedestrian_demand, args.seeds, decisions=args.decisions)
    return run_study(spec, args)
