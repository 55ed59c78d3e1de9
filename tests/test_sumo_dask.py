"""Sweeps on a Dask cluster (a LocalCluster on loopback) give the table a local process pool gives."""

import csv
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from chicken_traffic.cli import main

pytest.importorskip("distributed")

SCENARIO = Path(__file__).resolve().parents[1] / "scenarios" / "crosswalk.toml"
DETERMINISTIC = ["policy", "pedestrian_policy", "seed", "pedestrians_per_hour", "status", "run_dir", "vehicles_completed",
                 "pedestrians_completed", "vehicle_mean_delay_s", "interactions", "games_played", "near_misses", "collisions",
                 "collisions_per_1000_interactions"]


def test_a_local_dask_cluster_runs_the_same_sweep_as_local_processes(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(f'scenario = "{SCENARIO}"\npolicies = ["chicken", "always-yield"]\npedestrian_policies = ["assertive"]\n'
                    "pedestrian_demand = [400]\nseeds = [0, 1]\n[values]\nduration_s = [120]\n")
    for name, extra in (("local", []), ("dask", ["--dask", "local"])):
        assert main(["sweep", str(spec), "--out", str(tmp_path / name), "--jobs", "2", "--quiet", *extra]) == 0
    local, on_dask = (pq.read_table(tmp_path / name / "results.parquet").to_pylist() for name in ("local", "dask"))
    assert len(on_dask) == 4 and {r["status"] for r in on_dask} == {"complete"}
    assert [{k: r[k] for k in DETERMINISTIC} for r in on_dask] == [{k: r[k] for k in DETERMINISTIC} for r in local]
    assert sum(r["games_played"] for r in on_dask) > 0
    assert all((tmp_path / "dask" / r["run_dir"] / "summary.json").exists() for r in on_dask)
    tables = []
    for name in ("local", "dask"):
        with open(tmp_path / name / "comparison.csv") as handle:
            tables.append([{k: v for k, v in row.items() if not k.startswith("wall_seconds")} for row in csv.DictReader(handle)])
    assert tables[0] == tables[1] and len(tables[0]) == 2


def test_an_unreachable_scheduler_is_one_clear_error(tmp_path, capsys):
    import dask

    # a loopback port nobody listens on: the client gives up after Dask's connect timeout
    with dask.config.set({"distributed.comm.timeouts.connect": "2s"}):
        code = main(["compare", str(SCENARIO), "--policies", "chicken", "--duration", "30", "--quiet",
                     "--dask", "tcp://127.0.0.1:9", "--out", str(tmp_path)])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1 and "Traceback" not in err
