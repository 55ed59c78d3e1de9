"""``chicken-traffic sweep SPEC.toml --out DIR``: a study of every combination a spec lists, resumable.

The spec (TOML)::

    scenario = "crosswalk.toml"                  # relative to the spec file
    policies = ["chicken", "ttc-margin", "sumo-default", "always-yield", "never-yield"]
    pedestrian_policies = ["assertive", "chicken"]
    pedestrian_demand = [50, 200, 800]           # pedestrians.per_hour
    seeds = [0, 1, 2]
    decisions = false                            # per-step decisions.csv in every run
    [values]                                     # any scenario keys, dotted; each a list
    "penalties.vehicle_s" = [3, 10, 100, 1000, 1e6]

Every list but ``scenario`` may be left out (the scenario's value; every vehicle policy). The
product of the lists is run; see :mod:`chicken_traffic.sumo.sweep` for resuming, retries and Dask.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import TYPE_CHECKING

from chicken_traffic.commands.simulate import EXIT_INTERRUPTED
from chicken_traffic.errors import ChickenInputError

if TYPE_CHECKING:
    from chicken_traffic.sumo.sweep import SweepSpec

EXIT_RUNS_FAILED = 1
"""Every run was tried, some failed (after their retry): the outputs are written, report.md lists them."""


def add_execution_arguments(parser: argparse.ArgumentParser, default_out: Path) -> None:
    """The options of where and how a study runs, shared by ``sweep`` and ``compare``."""
    parser.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1), help="parallel runs (default: up to 2)")
    parser.add_argument("--dask", metavar="ADDRESS",
                        help="run on a Dask cluster: a scheduler address (tcp://host:8786; workers with one thread each "
                        "and --out on a shared file system) or 'local' (a LocalCluster of --jobs workers on this machine)")
    parser.add_argument("--out", type=Path, default=default_out, help=f"output directory (default {default_out})")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "sweep",
        help="a resumable study: every combination of a spec's policies, demands, seeds and scenario values",
        description="Run the product of a sweep spec's lists (see chicken_traffic/commands/sweep.py); rerunning skips "
        "finished runs. Writes results.parquet, comparison.csv (means with 95% intervals), pareto, comparison and "
        "vehicle_delay figures (PNG, SVG), report.md and each run's outputs (runs/) to --out.",
    )
    parser.add_argument("spec", type=Path, help="sweep spec TOML file, e.g. scenarios/sweeps/penalty.toml")
    parser.add_argument("--decisions", action="store_true", help="write each run's per-step decisions.csv (large)")
    add_execution_arguments(parser, Path("results/sweep"))
    parser.set_defaults(func=run)


def run_study(spec: SweepSpec, args: argparse.Namespace) -> int:
    """Run a spec with the execution options of ``args``; print the table and the files; the exit code."""
    from chicken_traffic.sumo import study, sweep

    if args.jobs < 1:
        raise ChickenInputError(f"--jobs must be at least 1, got {args.jobs}")
    args.out.mkdir(parents=True, exist_ok=True)
    result = sweep.run_sweep(spec, args.out, jobs=args.jobs, dask=args.dask, progress=not args.quiet)
    rows, written = study.write_outputs(spec, result, args.out)
    print(study.format_table(rows, spec.group_columns))
    for failure in result.failed:
        print(f"FAILED {failure['run_dir']}: {failure['error']}")
    for path in written:
        print(path)
    if result.interrupted:
        print(f"{args.out} (INCOMPLETE: interrupted; run the same command again to resume)")
        return EXIT_INTERRUPTED
    return EXIT_RUNS_FAILED if result.failed else 0


def run(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from chicken_traffic.sumo.sweep import load_spec

    spec = load_spec(args.spec)
    return run_study(replace(spec, decisions=True) if args.decisions else spec, args)
