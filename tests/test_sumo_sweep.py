"""``chicken-traffic sweep`` as a person uses it: spec errors, [values] reaching the runs, a failing run,
Ctrl-C and resuming (real SUMO runs through libsumo, kept short)."""

from __future__ import annotations

import csv
import gzip
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from chicken_traffic.cli import main
from chicken_traffic.sumo.nets import resolve_net

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "crosswalk.toml"
CLI = [sys.executable, "-m", "chicken_traffic.cli"]
DETERMINISTIC = ["policy", "pedestrian_policy", "pedestrians_per_hour", "seed", "status", "run_dir", "vehicles_completed",
                 "pedestrians_completed", "vehicle_mean_delay_s", "pedestrian_mean_delay_s", "interactions", "games_played",
                 "near_misses", "collisions", "collisions_sumo", "collisions_geometric", "collisions_per_1000_interactions",
                 "near_misses_per_hour"]
"""Columns of results.parquet that a rerun reproduces exactly (wall time and attempts differ)."""


def write_spec(path: Path, body: str, scenario: Path = SCENARIO) -> Path:
    path.write_text(f'scenario = "{os.path.relpath(scenario, path.parent)}"\n' + body)
    return path


def results(out: Path, columns: list[str] = DETERMINISTIC) -> list[dict]:
    return [{c: row[c] for c in columns} for row in pq.read_table(out / "results.parquet").to_pylist()]


def comparison(out: Path) -> list[dict]:
    with open(out / "comparison.csv") as handle:
        return [{k: v for k, v in row.items() if not k.startswith("wall_seconds")} for row in csv.DictReader(handle)]


@pytest.mark.parametrize("body, message", [
    ('policies = ["chicken"]\nwarp = 9\n', "unknown key 'warp'; allowed: scenario, policies"),
    ('[values]\n"penalties.vehicle_z" = [1, 2]\n', "[values] key 'penalties.vehicle_z' is not a scenario key"),
    ('[values]\npenalties = [1, 2]\n', "[values] key 'penalties' is a table; name one of its keys"),
    ('[values]\n"penalties.vehicle_s" = [3, -1]\n', "scenario setting 'penalties.vehicle_s' must be a number in (0, 1e+07] s, got -1"),
    ('[values]\n"seed" = [1, 2]\n', "[values] may not set 'seed': list it in 'seeds'"),
    ('[values]\nduration_s = []\n', "[values] 'duration_s' must be a non-empty list"),
    ("seeds = []\n", "'seeds' must be a non-empty list"),
    ("seeds = [0, -1]\n", "'seeds' must be non-negative integers"),
    ("seeds = [1, 1]\n", "'seeds' lists 1 more than once"),
    ('policies = ["chicken", "polite"]\n', "'policies': 'polite' is not one of chicken, ttc-margin"),
    ('pedestrian_policies = ["reckless"]\n', "'pedestrian_policies': 'reckless' is not one of"),
    ("pedestrian_demand = [100, -5]\n", "'pedestrians.per_hour' must be a number in [0, 1e+06], got -5"),
    ("decisions = 1\n", "'decisions' must be true or false"),
    ("[values]\nstep_length_s = [0.5, 0.3]\n", "'decision_period_s' must be a whole multiple of 'step_length_s'"),
])
def test_spec_errors_are_one_line_with_exit_code_2_before_anything_runs(tmp_path, capsys, body, message):
    spec = write_spec(tmp_path / "spec.toml", body)
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("chicken-traffic sweep: error: sweep spec: ") and message in err and "\n" not in err
    assert not (tmp_path / "out" / "runs").exists()


def test_a_spec_without_a_scenario_or_with_a_missing_one_is_one_line(tmp_path, capsys):
    spec = tmp_path / "spec.toml"
    spec.write_text("seeds = [0]\n")
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out")]) == 2
    assert "'scenario' must name the scenario TOML file" in capsys.readouterr().err
    spec.write_text('scenario = "nowhere.toml"\n')
    assert main(["sweep", str(spec), "--out", str(tmp_path / "out")]) == 2
    assert f"scenario file {tmp_path / 'nowhere.toml'} does not exist" in capsys.readouterr().err


def test_the_example_spec_plans_every_combination_in_its_own_directory(tmp_path):
    from chicken_traffic.sumo.sweep import load_spec, plan

    spec = load_spec(ROOT / "scenarios" / "sweeps" / "penalty.toml")
    tasks = plan(spec, tmp_path)
    assert spec.values == {"penalties.vehicle_s": (3.0, 10.0, 100.0, 1000.0, 1e6)} and spec.decisions is False
    assert len(tasks) == 5 * 2 * 3 * 3 * 5 == len({task.out_dir for task in tasks})
    assert tasks[0].out_dir == tmp_path / "runs" / "chicken__assertive__ped50__seed0__penalties.vehicle_s=3"
    assert {task.scenario["penalties"]["vehicle_s"] for task in tasks} == {3.0, 10.0, 100.0, 1000.0, 1e6}


def first_vehicle_yield_probs(run_dir: Path) -> dict[tuple[str, str], float]:
    """Each interaction's first game: (vehicle boxes, pedestrian boxes) -> the vehicle's yield probability."""
    with gzip.open(run_dir / "interactions.csv.gz", "rt") as handle:  # a study's outputs are gzipped
        return {(row["vehicle_boxes"], row["pedestrian_boxes"]): float(row["vehicle_yield_prob"])
                for row in csv.DictReader(handle) if row["vehicle_yield_prob"]}


def test_values_reach_the_runs_and_their_table(tmp_path):
    spec = write_spec(tmp_path / "spec.toml", 'policies = ["chicken"]\npedestrian_policies = ["assertive"]\n'
                      'pedestrian_demand = [800]\nseeds = [0, 1]\n[values]\nduration_s = [120]\npenalties.vehicle_s = [3, 1e6]\n')
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--quiet"]) == 0
    rows = results(out, ["seed", "penalties.vehicle_s", "duration_s", "run_dir", "sim_seconds", "status"])
    assert sorted((r["seed"], r["penalties.vehicle_s"]) for r in rows) == [(0, 3.0), (0, 1e6), (1, 3.0), (1, 1e6)]
    assert {(r["duration_s"], r["sim_seconds"], r["status"]) for r in rows} == {(120.0, 120.0, "complete")}
    for row in rows:
        run_dir = out / row["run_dir"]
        assert run_dir.name.endswith(f"__duration_s=120__penalties.vehicle_s={'3' if row['penalties.vehicle_s'] == 3 else '1000000'}")
        recorded = json.loads((run_dir / "summary.json").read_text())["run"]
        assert recorded["scenario"]["penalties"]["vehicle_s"] == row["penalties.vehicle_s"]
        assert not list(run_dir.glob("decisions.csv*"))  # a study writes per-step decisions only when asked
    compared = 0
    for seed in (0, 1):
        # in a state met in both runs, the vehicle that a crash costs 1e6 s yields more often than one it costs 3 s
        fearful, bold = (first_vehicle_yield_probs(out / "runs" / f"chicken__assertive__ped800__seed{seed}__duration_s=120"
                                                   f"__penalties.vehicle_s={u}") for u in ("1000000", "3"))
        common = set(fearful) & set(bold)
        assert all(fearful[state] > bold[state] for state in common)
        compared += len(common)
    assert compared >= 5
    table = comparison(out)
    assert [(r["penalties.vehicle_s"], r["runs"], r["seeds"], r["complete"]) for r in table] == \
           [("3.0", "2", "0 1", "True"), ("1000000.0", "2", "0 1", "True")]
    report = (out / "report.md").read_text()
    assert "![pareto](pareto.png)" in report and "| penalties.vehicle_s |" in report.replace("duration_s | ", "")
    for stem in ("pareto", "comparison", "vehicle_delay"):
        assert (out / f"{stem}.png").stat().st_size > 10_000 and (out / f"{stem}.svg").exists()


def test_decisions_are_written_when_asked_and_asking_reruns_finished_runs(tmp_path):
    spec = write_spec(tmp_path / "spec.toml", 'policies = ["chicken"]\npedestrian_policies = ["assertive"]\npedestrian_demand = [800]\n'
                      "seeds = [0]\n[values]\nduration_s = [60]\n")
    out = tmp_path / "out"
    run_dir = out / "runs" / "chicken__assertive__ped800__seed0__duration_s=60"
    assert main(["sweep", str(spec), "--out", str(out), "--quiet"]) == 0
    assert not list(run_dir.glob("decisions.csv*"))
    assert main(["sweep", str(spec), "--out", str(out), "--quiet", "--decisions"]) == 0
    with gzip.open(run_dir / "decisions.csv.gz", "rt") as handle:
        decided = list(csv.DictReader(handle))
    assert len(decided) > 0 and {row["vehicle_policy"] for row in decided} == {"chicken"}
    assert results(out, ["attempts"]) == [{"attempts": 1}]  # run again, not skipped


def refused_net(tmp_path: Path) -> Path:
    """The crosswalk net with a junction type SUMO does not know: it refuses to load it (our net reader does not look)."""
    path = tmp_path / "refused.net.xml"
    path.write_text(resolve_net("crosswalk").read_text().replace('type="dead_end"', 'type="no_such_type"'))
    return path


def test_a_failing_run_is_retried_once_and_recorded_while_the_others_complete(tmp_path, capsys):
    spec = write_spec(tmp_path / "spec.toml", 'policies = ["chicken"]\npedestrian_policies = ["assertive"]\npedestrian_demand = [200]\n'
                      f'seeds = [0, 1]\n[values]\nduration_s = [60]\nnet = ["crosswalk", "{refused_net(tmp_path)}"]\n')
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--quiet"]) == 1
    printed = capsys.readouterr().out
    rows = results(out, ["seed", "net", "status", "attempts", "error", "run_dir", "sim_seconds"])
    good = [r for r in rows if r["net"] == "crosswalk"]
    bad = [r for r in rows if r["net"] != "crosswalk"]
    assert [(r["status"], r["attempts"], r["sim_seconds"]) for r in good] == [("complete", 1, 60.0)] * 2
    assert [(r["status"], r["attempts"]) for r in bad] == [("failed", 2)] * 2
    for row in bad:
        assert "SUMO could not start the scenario: Error: Unknown to-node 'E' for edge 'CE'" in row["error"]
        failure = json.loads((out / row["run_dir"] / "failure.json").read_text())
        assert failure["attempts"] == 2 and len(failure["errors"]) == 2 and failure["errors"][0] == failure["errors"][1]
        assert f"FAILED {row['run_dir']}" in printed
    table = {r["net"]: r for r in comparison(out)}
    assert (table["crosswalk"]["runs"], table["crosswalk"]["failed"], table["crosswalk"]["complete"]) == ("2", "0", "True")
    bad_group = table[bad[0]["net"]]
    assert (bad_group["runs"], bad_group["failed"], bad_group["complete"], bad_group["vehicle_mean_delay_s"]) == ("0", "2", "False", "nan")
    assert "## Failed runs" in (out / "report.md").read_text()


def test_a_sweep_killed_midway_resumes_to_the_table_of_an_uninterrupted_one(tmp_path):
    # six 300 s runs (~1.4 s each here), two at a time: killed once one has finished, the sweep is midway unless
    # the signal comes two runs' time late
    spec = write_spec(tmp_path / "spec.toml", 'policies = ["sumo-default", "never-yield"]\npedestrian_policies = ["assertive"]\n'
                      "pedestrian_demand = [400]\nseeds = [0, 1, 2]\n[values]\nduration_s = [300]\n")
    killed, whole = tmp_path / "killed", tmp_path / "whole"
    process = subprocess.Popen([*CLI, "sweep", str(spec), "--out", str(killed), "--jobs", "2"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)

    def finished() -> list[Path]:
        return [p for p in killed.glob("runs/*/summary.json") if '"run":' in p.read_text()]

    deadline = time.monotonic() + 120
    while not finished() and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.05)
    process.send_signal(signal.SIGINT)
    out, err = process.communicate(timeout=120)
    assert process.returncode == 130 and "Traceback" not in err and "INCOMPLETE" in out
    assert "done 0, failed 0, left 6" in err  # the progress bar
    before = {p.parent.name: p.stat().st_mtime_ns for p in finished()}
    assert 1 <= len(before) < 6, "the sweep was not interrupted midway"
    assert len(pq.read_table(killed / "results.parquet")) >= len(before)  # the tables of what had finished

    assert main(["sweep", str(spec), "--out", str(killed), "--quiet"]) == 0
    assert {name: (killed / "runs" / name / "summary.json").stat().st_mtime_ns for name in before} == before  # not redone
    resumed = pq.read_table(killed / "results.parquet").to_pylist()
    assert sorted(r["attempts"] for r in resumed) == [0] * len(before) + [1] * (6 - len(before))
    assert main(["sweep", str(spec), "--out", str(whole), "--quiet"]) == 0
    assert results(killed) == results(whole) and len(results(whole)) == 6
    assert comparison(killed) == comparison(whole)


def test_sigterm_stops_a_sweep_like_ctrl_c(tmp_path):
    spec = write_spec(tmp_path / "spec.toml", 'policies = ["chicken"]\npedestrian_policies = ["assertive"]\n'
                      "pedestrian_demand = [800]\nseeds = [0, 1, 2, 3]\n[values]\nduration_s = [600]\n")
    out = tmp_path / "out"
    # 600 s runs (~2.8 s each): at 300 s a busy machine's late signal found the second run finished too
    process = subprocess.Popen([*CLI, "sweep", str(spec), "--out", str(out), "--jobs", "1", "--quiet"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not list(out.glob("runs/*/summary.json")) and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.05)
    process.send_signal(signal.SIGTERM)
    stdout, err = process.communicate(timeout=120)
    assert process.returncode == 130 and "Traceback" not in err and "INCOMPLETE" in stdout
    rows = results(out, ["seed", "status", "run_dir"])
    assert rows[0]["status"] == "complete" and 1 <= len(rows) <= 2  # what finished is kept, the run in flight stopped
    assert all(row["status"] == "incomplete" for row in rows[1:])
    assert sorted(p.name for p in (out / "runs").iterdir()) == [Path(row["run_dir"]).name for row in rows]  # the rest never started


@pytest.mark.parametrize("spec", sorted((Path(__file__).resolve().parents[1] / "scenarios" / "sweeps").glob("*.toml")),
                         ids=lambda p: p.stem)
def test_every_shipped_study_spec_loads_and_plans_distinct_runs(spec, tmp_path):
    from chicken_traffic.sumo.sweep import load_spec, plan

    tasks = plan(load_spec(spec), tmp_path)
    assert len(tasks) >= 8 and len({task.out_dir for task in tasks}) == len(tasks)
