"""``chicken-traffic solve``: the diagonal of the game table, as a table or JSON."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from chicken_traffic.solver import X, Y, check_save, solve


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("solve", help="solve the game and print the diagonal yield probabilities and values")
    parser.add_argument("--u-crash", type=float, nargs="+", default=[100.0], metavar="SECONDS",
                        help="crash penalty in seconds: one for both players, or two: player Y then player X (default 100)")
    parser.add_argument("--size", type=int, default=30, help="table size N: states 0..N-1 for each player (default 30)")
    parser.add_argument("--u-time", type=float, default=1.0, help="cost of one tick (default 1)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.add_argument("--out", metavar="TABLE.npz", help="also save the whole table to this .npz file (Solution.load reads it); "
                        "the name must end in .npz, as numpy would otherwise append it. The full table takes "
                        "32 bytes per state in memory (--size 20000: 12.8 GB); a size beyond the memory available is refused")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    u_crash = args.u_crash[0] if len(args.u_crash) == 1 else tuple(args.u_crash)
    if args.out:  # a bad name, a table too large for memory or an unwritable directory: found before the solve
        check_save(args.out, args.size)
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)  # as every other --out: results/... on a fresh clone
    solution = solve(u_crash, size=args.size, u_time=args.u_time)
    if args.out:
        solution.save(args.out)
    probs, values = solution.diagonal()
    rows = [
        {"n": n, "yield_prob_y": probs[n, Y], "yield_prob_x": probs[n, X], "value_y": values[n, Y], "value_x": values[n, X]}
        for n in range(2, solution.size)
    ]
    if args.json:
        print(json.dumps({"u_crash": list(solution.u_crash), "u_time": solution.u_time, "size": solution.size, "diagonal": rows}, indent=2))
        return 0
    print(f"U_crash (Y, X) = {solution.u_crash}, U_time = {solution.u_time:g}; state (n, n)")
    print(f"{'n':>4} {'P_Y(SLOW)':>10} {'P_X(SLOW)':>10} {'V_Y':>10} {'V_X':>10}")
    for row in rows:
        print(f"{row['n']:>4} {row['yield_prob_y']:>10.4f} {row['yield_prob_x']:>10.4f} {row['value_y']:>10.4f} {row['value_x']:>10.4f}")
    return 0
