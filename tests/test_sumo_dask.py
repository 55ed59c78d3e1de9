"""Policy sweeps on a Dask cluster (a LocalCluster on loopback) give the runs a local pool gives."""

from pathlib import Path

import pytest

from chicken_traffic.cli import main
from chicken_traffic.sumo import study
from chicken_traffic.sumo.scenario import load_scenario

pytest.importorskip("distributed")

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "crosswalk.toml"
DETERMINISTIC = ["policy", "pedestrian_policy", "seed", "pedestrians_per_hour", "vehicles_completed", "pedestrians_completed",
                 "vehicle_mean_delay_s", "interactions", "games_played", "near_misses", "collisions"]


def test_a_local_dask_cluster_runs_the_same_sweep_as_local_processes(tmp_path):
    scenario = load_scenario(SCENARIO).with_overrides(duration_s=120.0)
    sweep = (scenario, ["chicken", "always-yield"], ["assertive"], [0, 1], [400.0])
    local, local_complete = study.run_matrix(*sweep, tmp_path / "local", jobs=2, progress=False)
    on_dask, dask_complete = study.run_matrix(*sweep, tmp_path / "dask", jobs=2, progress=False, dask="local")
    key = lambda s: (s["policy"], s["seed"])
    assert local_complete and dask_complete and len(on_dask) == 4
    assert [{k: s[k] for k in DETERMINISTIC} for s in sorted(on_dask, key=key)] == \
           [{k: s[k] for k in DETERMINISTIC} for s in sorted(local, key=key)]
    assert sum(s["games_played"] for s in on_dask) > 0
    assert all((tmp_path / "dask" / "runs" / study.run_name(s["policy"], "assertive", 400.0, s["seed"]) / "summary.json").exists()
               for s in on_dask)


def test_an_unreachable_scheduler_is_one_clear_error(tmp_path, capsys):
    import dask

    # a loopback port nobody listens on: the client gives up after Dask's connect timeout
    with dask.config.set({"distributed.comm.timeouts.connect": "2s"}):
        code = main(["compare", str(SCENARIO), "--policies", "chicken", "--duration", "30", "--quiet",
                     "--dask", "tcp://127.0.0.1:9", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err
