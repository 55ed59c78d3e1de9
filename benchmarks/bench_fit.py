"""Fit speed: 10,000 observations in under 2 s (issue 6), against two baselines in the same process.

- *paper-style*: the log-likelihood of the paper's seven candidate penalties, each table solved
  with the nashpy per-cell reference (the algorithm the pod's node ran): no optimum, no interval.
- *bare grid*: the per-observation Bernoulli log-likelihood with an uncached ``solve_table`` for
  each of the same 141 grid penalties ``fit_u_crash`` scans: no refinement, no interval.

``fit_u_crash`` scans the grid, refines the optimum by golden section and bisects both ends of
the profile-likelihood interval (about 200 penalties in all). Every timing starts with an empty
solver cache. Run: ``.venv/bin/python benchmarks/bench_fit.py``.
"""

from __future__ import annotations

import time

import numpy as np

from chicken_traffic import solver
from chicken_traffic.experiment import collect_rows, simulate
from chicken_traffic.fit import PAPER_CANDIDATES, filter_observations, fit_observations, fit_u_crash, observations_from_columns
from chicken_traffic.reference import reference_solve

COUNT = 10_000


def cold(function, *args, repeats: int = 3) -> float:
    """Best wall time of ``function(*args)`` over ``repeats``, each with an empty solver cache."""
    times = []
    for _ in range(repeats):
        solver._solved.clear()
        start = time.perf_counter()
        function(*args)
        times.append(time.perf_counter() - start)
    return min(times)


def bernoulli(yield_prob: np.ndarray, boxes: np.ndarray, slow: np.ndarray) -> float:
    p = np.clip(yield_prob[boxes, boxes, 0], 1e-12, 1 - 1e-12)
    return float(np.sum(np.where(slow, np.log(p), np.log1p(-p))))


def paper_style(boxes: np.ndarray, slow: np.ndarray) -> list[float]:
    size = int(boxes.max()) + 1
    return [bernoulli(reference_solve(u, size).yield_prob, boxes, slow) for u in PAPER_CANDIDATES]


def bare_grid(boxes: np.ndarray, slow: np.ndarray) -> float:
    size = int(boxes.max()) + 1
    best, best_ll = 0.0, -np.inf
    for u in np.geomspace(0.6, 1e6, 141):
        ll = bernoulli(solver.solve_table(float(u), size).yield_prob, boxes, slow)
        if ll > best_ll:
            best, best_ll = float(u), ll
    return best


def main() -> None:
    # the simulated experiment with enough subjects for 10,000 filtered observations
    rows = collect_rows(list(simulate({"u_crash": 3.0, "subjects": 180, "crossings": 20, "seed": 0})))
    observations = observations_from_columns(rows)
    kept, _ = filter_observations(observations)
    boxes, slow = kept.pedestrian_boxes[:COUNT], kept.slow[:COUNT]
    assert len(boxes) == COUNT, f"only {len(boxes)} observations"

    table = []
    paper = cold(paper_style, boxes, slow, repeats=1)
    grid = cold(bare_grid, boxes, slow, repeats=1)
    ours = cold(fit_u_crash, boxes, slow)
    table.append((f"fit {COUNT:,} observations", f"{paper:.2f} s paper-style", f"{ours:.3f} s", f"{paper / ours:.0f}x faster", "< 2 s", ours < 2.0))
    table.append(("  (against the bare grid)", f"{grid:.3f} s bare grid", f"{ours:.3f} s", f"{grid / ours:.1f}x", "", True))
    pipeline = cold(fit_observations, observations)
    table.append((f"filter + fit ({len(observations):,} rows)", "", f"{pipeline:.3f} s", "", "", True))
    reading = cold(observations_from_columns, rows, repeats=1)
    table.append((f"read {len(observations):,} rows (columns)", "", f"{reading:.3f} s", "", "", True))
    far = np.random.default_rng(0).integers(2, 501, COUNT)  # SUMO-scale distances: up to 100 m
    far_fit = cold(fit_u_crash, far, np.random.default_rng(1).random(COUNT) < 0.1, repeats=1)
    table.append((f"fit {COUNT:,} obs, boxes up to 500", "", f"{far_fit:.2f} s", "", "", True))

    print(f"{'measure':<34} {'baseline':<20} {'chicken-traffic':<16} {'ratio':<12} {'target':<8} met")
    for name, baseline, value, ratio, target, met in table:
        print(f"{name:<34} {baseline:<20} {value:<16} {ratio:<12} {target:<8} {'yes' if met else 'NO'}")


if __name__ == "__main__":
    main()
