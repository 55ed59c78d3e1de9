"""Solver and decision-module speed, measured against the nashpy reference in the same process.

Targets (issue 2): >= 1,000x faster than the per-cell nashpy reference at sizes 30 and 40;
a full 2,000 x 2,000 table in under a second; 10,000 batch decisions in under 50 ms.
Issue 11: ``solve_many`` of 1,000 penalties at size 30 >= 20,000x the nashpy reference per table;
200 penalties at size 500 (the fit's search) in under 0.5 s.
Run: ``make bench`` or ``.venv/bin/python benchmarks/bench_solver.py``.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from chicken_traffic import ChickenController, solve_many, solve_table
from chicken_traffic.cli import report_missing_extras
from chicken_traffic.reference import reference_solve


def best_of(repeats: int, function, *args) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function(*args)
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    rows, references = [], {}
    reference_solve(100.0, 4)  # import nashpy (and scipy) outside the timings
    for size in (30, 40):
        reference = references[size] = best_of(1, reference_solve, 100.0, size)
        fast = best_of(20, solve_table, 100.0, size)
        ratio = reference / fast
        rows.append((f"solve size {size}", f"{reference:.3f} s nashpy", f"{fast * 1e3:.2f} ms", f"{ratio:,.0f}x faster", ">= 1,000x", ratio >= 1000))

    many = np.exp(np.linspace(np.log(0.6), np.log(1000.0), 1000))
    batched = best_of(5, solve_many, many, 30) / len(many)
    one_by_one = best_of(3, lambda: [solve_table(u, 30) for u in many[:100]]) / 100
    ratio = references[30] / batched
    rows.append(("solve_many 1,000 x size 30", f"{one_by_one * 1e6:.0f} us/table alone", f"{batched * 1e6:.1f} us/table",
                 f"{ratio:,.0f}x nashpy", ">= 20,000x", ratio >= 20_000))
    fit_case = best_of(1, solve_many, np.exp(np.linspace(0.0, np.log(1000.0), 200)), 500)
    alone = best_of(3, solve_table, 3.0, 500) * 200
    rows.append(("solve_many 200 x size 500", f"{alone:.2f} s one by one", f"{fit_case:.2f} s", f"{alone / fit_case:.1f}x faster",
                 "< 0.5 s", fit_case < 0.5))

    big = best_of(3, solve_table, 100.0, 2000)
    rows.append(("solve size 2000", "", f"{big:.3f} s", "", "< 1 s", big < 1.0))

    rng = np.random.default_rng(0)
    k = 10_000
    controller = ChickenController(seed=0)
    path = np.array([(0.0, 0.0), (5.0, 0.0), (10.0, 3.0), (12.0, 8.0)])
    args = (np.zeros((k, 2)), path, rng.uniform(-5, 5, (k, 2)), rng.normal(0, 0.4, (k, 2)))
    batch = best_of(10, controller.decide_batch, *args)
    single = best_of(3, lambda: [controller.decide(args[0][i], path, args[2][i], args[3][i]) for i in range(1000)]) / 1000
    rows.append((f"decide_batch {k:,} pairs", f"{single * k * 1e3:.0f} ms one by one", f"{batch * 1e3:.1f} ms",
                 f"{single * k / batch:,.0f}x faster", "< 50 ms", batch < 0.05))
    distances = (rng.uniform(0, 5, k), rng.uniform(0, 10, k))
    by_distance = best_of(10, controller.decide_distances, *distances)
    rows.append((f"decide_distances {k:,} pairs", "", f"{by_distance * 1e3:.1f} ms", "", "", True))

    print(f"{'measure':<28} {'baseline':<22} {'chicken-traffic':<16} {'ratio':<16} {'target':<10} met")
    for name, baseline, ours, ratio, target, met in rows:
        print(f"{name:<28} {baseline:<22} {ours:<16} {ratio:<16} {target:<10} {'yes' if met else 'NO'}")


if __name__ == "__main__":
    # the nashpy baseline comes with the [dev] extra: without it one line says so
    sys.exit(report_missing_extras("bench_solver.py", main))
