"""Solver and decision-module speed, measured against the nashpy reference in the same process.

Targets (issue 2): >= 1,000x faster than the per-cell nashpy reference at sizes 30 and 40;
a full 2,000 x 2,000 table in under a second; 10,000 batch decisions in under 50 ms.
Run: ``make bench`` or ``.venv/bin/python benchmarks/bench_solver.py``.
"""

from __future__ import annotations

import time

import numpy as np

from chicken_traffic import ChickenController, solve_table
from chicken_traffic.reference import reference_solve


def best_of(repeats: int, function, *args) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function(*args)
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    rows = []
    reference_solve(100.0, 4)  # import nashpy (and scipy) outside the timings
    for size in (30, 40):
        reference = best_of(1, reference_solve, 100.0, size)
        fast = best_of(20, solve_table, 100.0, size)
        ratio = reference / fast
        rows.append((f"solve size {size}", f"{reference:.3f} s nashpy", f"{fast * 1e3:.2f} ms", f"{ratio:,.0f}x faster", ">= 1,000x", ratio >= 1000))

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
    main()
