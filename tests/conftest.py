import os
import signal
from pathlib import Path

# One BLAS thread per test process, set before numpy loads (here and in every command a test starts): OpenBLAS's
# threads spin while they wait, and on two cores, two pytest-xdist workers each spinning a second thread took the
# population fits three times the CPU (test_population's spread test: 30 s of CPU against 10 s on one thread).
for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")

import pytest  # noqa: E402
from hypothesis import settings  # noqa: E402

# CI runs the same examples every time; locally hypothesis explores afresh.
settings.register_profile("ci", derandomize=True, deadline=None)
settings.register_profile("dev", deadline=None)
# `make mutation` reruns the tests once per mutant: the same examples every time, so a mutant's verdict does not
# depend on the draw, and fewer of them (the pinned boundaries do the killing)
settings.register_profile("mutation", derandomize=True, deadline=None, max_examples=50)
settings.load_profile("ci" if os.environ.get("CI") else "dev")

# A shell that starts the suite in the background (or a CI runner) may hand it SIGINT ignored, and
# an ignored signal stays ignored in every child: the Ctrl-C tests' commands would never see theirs.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


def pytest_configure(config) -> None:
    # pytest-xdist registers it; without xdist (a plain serial `pytest`) the mark is inert and must not warn
    config.addinivalue_line("markers", "xdist_group(name): run these tests on one pytest-xdist worker")


SHARED_RUNS = {"openpodcar_chicken_run": "openpodcar"}
"""Session-scoped runs that tests of several modules read, and the xdist group that keeps those tests together."""
SLOW_FIRST = ("test_sumo_sweep", "test_sumo_dask", "test_highway_rollout", "test_sumo_cli", "test_population",
              "test_highway_envelope", "test_safety", "test_sumo_city", "test_sumo_baseline", "test_sumo_runner",
              "test_sumo_right_of_way", "test_sumo_any_net")
"""Modules of many-second tests, handed out first under xdist, so that none of them is the last test of the run
while the other worker idles (xdist hands out the shared groups, largest first, then the rest in collection order)."""


def pytest_collection_modifyitems(config, items) -> None:
    """Under `make test` (pytest-xdist, --dist loadgroup) the tests of a module that share a module-scoped fixture
    (one SUMO run, one node process, ...) go to one worker, so that fixture runs once, not once per worker, and so do
    the tests of a shared session-scoped run; every other test is handed to whichever worker is free."""
    for item in items:
        definitions = getattr(item, "_fixtureinfo", None)
        if definitions is None:
            continue
        shared = [group for name, group in SHARED_RUNS.items() if name in item.fixturenames]
        if shared:
            item.add_marker(pytest.mark.xdist_group(shared[0]))
        elif any(d.scope == "module" for defs in definitions.name2fixturedefs.values() for d in defs):
            item.add_marker(pytest.mark.xdist_group(item.module.__name__))
    if os.environ.get("PYTEST_XDIST_WORKER"):  # every worker collects the same order; a serial run keeps the files' order
        items.sort(key=lambda item: getattr(item, "module", None) is None or item.module.__name__ not in SLOW_FIRST)


@pytest.fixture(scope="session")
def openpodcar_chicken_run(tmp_path_factory) -> Path:
    """The paper's scenario as the pure game plays it (safety "none", the chicken pod against chicken pedestrians,
    seed 0), 120 trials simulated once through ``chicken-traffic simulate``: its output directory. The fit of its
    decisions (test_fit_readers) and the pedestrians' speeds (test_sumo_runner) read the same run."""
    from chicken_traffic.cli import main

    directory = tmp_path_factory.mktemp("openpodcar")
    scenario = directory / "openpodcar.toml"  # the paper's pure model: the game's decisions as they are
    scenario.write_text('safety = "none"\n' + (Path(__file__).resolve().parents[1] / "scenarios" / "openpodcar.toml").read_text())
    out = directory / "sumo"
    assert main(["simulate", str(scenario), "--duration", "7200", "--seed", "0", "--out", str(out), "--quiet"]) == 0
    return out
