"""``chicken-traffic fit``: the pedestrians' crash penalty by maximum likelihood, with Fig. 7 and Fig. 8."""

from __future__ import annotations

import argparse
import sys
import tempfile
import warnings
from pathlib import Path
from types import ModuleType
from typing import Any

from chicken_traffic.errors import ChickenInputError


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "fit",
        help="fit the pedestrians' crash penalty to observed yields (report.json, Fig. 7, Fig. 8)",
        description="Filter observations as the paper did (first 2 m of each crossing, repeats in the final box, "
        "uninteresting states), fit U_crash by maximum likelihood with a profile-likelihood 95% interval, and "
        "write report.json, yield_by_distance.csv, profile_likelihood.csv and Fig. 7 / Fig. 8 as PNG and SVG. "
        "DATA: observation CSV/Parquet files (columns in chicken_traffic.fit), the SUMO runner's decisions.csv, "
        "or .mcap recordings of /chicken_game_info (one subject each).",
    )
    parser.add_argument("data", nargs="+", type=Path, metavar="DATA", help="observation files (.csv, .parquet, .mcap)")
    parser.add_argument("--out", type=Path, required=True, metavar="DIR", help="output directory")
    parser.add_argument("--state", choices=["pedestrian", "game"], default="pedestrian",
                        help="fit at the pedestrian's box count, as the paper (default), or at the state the controller played")
    parser.add_argument("--skip-first-m", type=float, default=2.0, metavar="M", help="metres dropped at the start of each crossing (default 2)")
    parser.add_argument("--pedestrian-box", type=float, default=0.2, metavar="M", help="metres per pedestrian box (default 0.2)")
    parser.add_argument("--vehicle-box", type=float, default=0.08, metavar="M", help="metres per vehicle box (default 0.08)")
    parser.add_argument("--slow-below", type=float, metavar="M/S",
                        help="inferred actions: SLOW below this walking speed (default: halfway between SLOW and FAST, 0.3)")
    parser.add_argument("--u-bounds", type=float, nargs=2, default=(0.6, 1e6), metavar=("LOW", "HIGH"),
                        help="search range of the penalty in seconds (default 0.6 1e6)")
    parser.add_argument("--population", action="store_true",
                        help="also fit the distribution of penalties across subjects (log U ~ Normal(log median, sigma)): "
                        "report.json's population entry, population_subjects.csv and the population figure")
    parser.add_argument("--no-plots", action="store_true", help="numbers only (no matplotlib needed)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from chicken_traffic import fit

    config = {"state": args.state, "skip_first_m": args.skip_first_m, "pedestrian_box": args.pedestrian_box,
              "vehicle_box": args.vehicle_box, "slow_below_m_s": args.slow_below, "u_bounds": tuple(args.u_bounds)}
    unknown, observations = _read_warning_of_unknown_columns(fit, args.data, config)
    kept, counts = fit.filter_observations(observations, config)
    _make_output_directory(args.out)  # a bad --out is found now, not after the fit
    extra = {"data": [str(p) for p in args.data], "unknown_columns": unknown}
    if args.population:  # its limits are checked before the single fit's minutes
        from chicken_traffic.fit.population import check_states

        check_states(fit.fitted_state(kept, args.state))
    try:
        result = fit.fit_filtered(kept, counts, config, progress=_progress_bar())
    except KeyboardInterrupt:
        fit.write_json(args.out / "report.json", {"complete": False, "filter_counts": counts, **extra})
        print(f"interrupted: wrote {args.out / 'report.json'} (incomplete: filter counts only)", file=sys.stderr)
        return 130
    population = None
    if args.population:
        from chicken_traffic.fit.population import fit_population

        population = fit_population(kept.subject, fit.fitted_state(kept, args.state), kept.slow, tuple(args.u_bounds))
        population_files = _write_population(population, args.out, plots=not args.no_plots)
        extra["population"] = {**population.report(), "files": [p.name for p in population_files]}
    written = fit.write_fit_outputs(result, counts, args.out, args.pedestrian_box, plots=not args.no_plots, **extra)
    if population is not None:
        written += population_files
    low, high = ("open" if result.lower_open else f"{result.ci95[0]:.3g}"), ("open" if result.upper_open else f"{result.ci95[1]:.3g}")
    verdict = f"U_crash = {result.u_crash_mle:.3g} s, 95% interval [{low}, {high}]" if result.signal else \
        f"the best penalty ({result.u_crash_mle:.3g} s) explains the actions no better than a constant yield probability"
    print(f"{result.status}: {verdict}; {result.n_observations} observations of {counts['recorded']} recorded")
    for path in written:
        print(path)
    return 0


def _make_output_directory(out: Path) -> None:
    """Create ``out`` and write a file into it (gone on close): an unwritable place is an OSError now,
    one line on the command line, not after the fit."""
    if out.exists() and not out.is_dir():
        raise ChickenInputError(f"--out {out} is a file; --out names the output directory")
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryFile(dir=out):
        pass


def _read_warning_of_unknown_columns(fit: ModuleType, data: list[Path], config: dict[str, Any]) -> tuple[list[str], Any]:
    """The columns the fit did not know and the observations; the reading's own warnings (unknown columns,
    a damaged recording) each printed as one stderr line."""
    ours = (fit.UnknownColumnsWarning, fit.RecordingDamagedWarning)
    with warnings.catch_warnings(record=True) as caught:
        for category in ours:
            warnings.simplefilter("always", category)
        observations = fit.read_observations(data, config)
    unknown: list[str] = []
    for warning in caught:
        if isinstance(warning.message, ours):
            unknown += getattr(warning.message, "columns", [])
            print(f"chicken-traffic fit: warning: {warning.message}", file=sys.stderr)
        else:  # not ours: shown as it would have been
            warnings.showwarning(warning.message, warning.category, warning.filename, warning.lineno)
    return unknown, observations


def _write_population(population, out: Path, plots: bool) -> list[Path]:
    """Each subject's posterior mean penalty as CSV, and the population figure."""
    import csv

    from chicken_traffic.fit.population import plot_population

    out.mkdir(parents=True, exist_ok=True)
    path = out / "population_subjects.csv"
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["subject", "posterior_mean_u_crash_s"])
        writer.writerows([str(s), f"{u:.6g}"] for s, u in zip(population.subjects.tolist(), population.posterior_mean_s.tolist()))
    median = "open" if population.median_ci95[0] is None else f"{population.median_ci95[0]:.3g}"
    print(f"population ({population.status}): median {population.median_s:.3g} s (95% from {median}), sigma {population.sigma:.2g}, "
          f"likelihood ratio against one shared penalty {population.likelihood_ratio_vs_single:.2f}")
    return [path, *(plot_population(population, out) if plots else [])]


def _progress_bar():
    """tqdm over the likelihood grid, to stderr; None when tqdm is not installed."""
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return lambda blocks: tqdm(blocks, desc="likelihood grid", unit="block", file=sys.stderr, leave=False)
