"""The test suite's wall time (issue 15: `make test` under 3 minutes on 2 cores), against a serial run of
the same suite in the same process as its baseline.

Runs ``pytest`` twice from the project root: serially (``-p no:xdist``), then as ``make test`` runs it
(``-n 2 --dist loadgroup``), each with hypothesis's ``ci`` profile so both draw the same examples, and
prints both wall times, their ratio and the target's verdict. Run: ``.venv/bin/python benchmarks/bench_tests.py``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET_S = 180.0
RUNS = {"serial": ["-p", "no:xdist"], "make test (2 workers)": ["-n", "2", "--dist", "loadgroup"]}


def timed_suite(options: list[str]) -> tuple[float, str]:
    """Wall time of the whole suite with ``options``, and pytest's summary line; exits if a test fails."""
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "pytest", *options], cwd=ROOT, env={**os.environ, "CI": "1"},
                          capture_output=True, text=True)
    elapsed = time.perf_counter() - start
    summary = done.stdout.strip().splitlines()[-1] if done.stdout.strip() else done.stderr.strip()[-200:]
    if done.returncode != 0:
        sys.exit(f"the suite failed ({' '.join(options)}): {summary}")
    return elapsed, summary


def main() -> None:
    times = {}
    for name, options in RUNS.items():
        times[name], summary = timed_suite(options)
        print(f"{name:>22}: {times[name]:6.1f} s  ({summary})", flush=True)
    serial, parallel = times.values()
    verdict = "met" if parallel < TARGET_S else "not met"
    print(f"{'ratio':>22}: {serial / parallel:.2f}x faster than serial; target < {TARGET_S:.0f} s: {verdict}")


if __name__ == "__main__":
    main()
