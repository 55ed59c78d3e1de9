"""How a study scales over Dask workers: runs a minute with 1 and 2 workers of a LocalCluster.

Runs the OSM city (``scenarios/city.toml``, 600 s, chicken vehicles and pedestrians) for 12 seeds
through ``run_sweep(..., dask="local")`` once per worker count, each into a fresh directory, and
prints runs a minute and the speed-up against one worker (cluster start-up included, as a user
sees it; the net and its extents are prepared by one untimed run first). Run: ``.venv/bin/python benchmarks/bench_dask.py``.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from chicken_traffic.sumo.scenario import load_scenario  # noqa: E402
from chicken_traffic.sumo.sweep import make_spec, run_sweep  # noqa: E402

RUNS = 12


def main() -> int:
    scenario = load_scenario(ROOT / "scenarios" / "city.toml")
    spec = make_spec(scenario, policies=["chicken"], pedestrian_policies=["chicken"], seeds=list(range(RUNS)))
    walls = {}
    with tempfile.TemporaryDirectory() as scratch:
        # one run first, untimed: it builds the net and measures its extents, which both counts then read
        run_sweep(make_spec(scenario, policies=["chicken"], pedestrian_policies=["chicken"], seeds=[RUNS]), Path(scratch) / "warm",
                  jobs=1, progress=False)
        for workers in (1, 2):
            started = time.perf_counter()
            run_sweep(spec, Path(scratch) / f"workers-{workers}", jobs=workers, dask="local", progress=False)
            walls[workers] = time.perf_counter() - started
    print(f"{'workers':>7}  {'wall s':>7}  {'runs/min':>8}  {'vs 1 worker':>11}")
    for workers, wall in walls.items():
        print(f"{workers:>7}  {wall:7.1f}  {RUNS * 60 / wall:8.1f}  {walls[1] / wall:10.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
