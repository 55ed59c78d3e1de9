"""``chicken-traffic curve``: the model lines of the paper's Fig. 7 and Fig. 8 as PNG, SVG and CSV."""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

from chicken_traffic.curves import model_curves
from chicken_traffic.controller import SETTING_RANGES
from chicken_traffic.settings import checked_number

PAPER_CANDIDATES = [2.0, 3.0, 10.0, 100.0, 1e3, 1e4, 1e6]


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "curve",
        help="plot the model's yield probability and reach-without-yield against the pedestrian's distance",
        description="The model lines of the paper's Fig. 7 (yield probability at each distance) and Fig. 8 "
        "(probability of reaching each distance without having yielded, the vehicle not yielding either).",
    )
    parser.add_argument("--u-crash", type=float, nargs="+", default=PAPER_CANDIDATES, metavar="SECONDS",
                        help="pedestrian crash penalties, one curve each (default: the paper's 2 3 10 100 1000 10000 1000000)")
    parser.add_argument("--vehicle-u-crash", type=float, metavar="SECONDS",
                        help="the vehicle's penalty (default: the same as the pedestrian's, as the paper's fit assumes)")
    parser.add_argument("--max-distance", type=float, default=4.0, help="furthest pedestrian distance in metres (default 4)")
    parser.add_argument("--pedestrian-box", type=float, default=0.2, help="metres per pedestrian box (default 0.2)")
    parser.add_argument("--out", type=Path, default=Path("results/curves"), help="output directory (default results/curves)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    low, high, unit = SETTING_RANGES["pedestrian_box"]
    box = checked_number("--pedestrian-box", args.pedestrian_box, low, high, low_inclusive=True, unit=unit)
    checked_number("--max-distance", args.max_distance, 2 * box, 1000 * box, low_inclusive=True, unit=f"m (2 to 1000 boxes of {box:g} m)")
    if args.vehicle_u_crash is not None:  # named as the user wrote it: the solver would say u_crash[1] (player X)
        low, high, unit = SETTING_RANGES["u_crash"]
        checked_number("--vehicle-u-crash", args.vehicle_u_crash, low, high, unit=unit)
    curves = {u: model_curves(u, args.max_distance, args.pedestrian_box, args.vehicle_u_crash) for u in args.u_crash}
    args.out.mkdir(parents=True, exist_ok=True)
    table = args.out / "model_curves.csv"
    with table.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["u_crash", "boxes", "distance_m", "yield_prob", "reach_without_yield"])
        for u, curve in curves.items():
            for row in zip(curve["boxes"], curve["distance_m"], curve["yield_prob"], curve["reach_without_yield"]):
                writer.writerow([f"{u:g}", int(row[0]), f"{row[1]:.3f}", f"{row[2]:.6f}", f"{row[3]:.6f}"])
    from chicken_traffic.plotting import plot_model_curves

    for path in [table, *plot_model_curves(curves, args.out)]:
        print(path)
    return 0
