"""The simulate and compare commands as a person uses them: tables, plots, errors, Ctrl-C."""

import csv
import json
import os
import re
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from chicken_traffic.cli import main
from interrupt import interrupt_when_stderr_shows

ROOT = Path(__file__).resolve().parents[1]
CLI = [sys.executable, "-m", "chicken_traffic.cli"]


def test_the_cli_stays_light():
    code = "import sys, chicken_traffic.cli as c; c.build_parser(); print(sorted(m for m in ('libsumo', 'traci', 'sumolib', 'matplotlib', 'tqdm') if m in sys.modules))"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip() == "[]"


def test_bad_input_is_one_line_and_exit_code_2(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('net = "crosswalk"\nwarp_speed = 9\n')
    assert main(["simulate", str(bad), "--out", str(tmp_path / "o")]) == 2
    error = capsys.readouterr().err.strip()
    assert error.startswith("chicken-traffic simulate: error: unknown scenario setting(s) warp_speed") and "\n" not in error
    assert main(["simulate", str(tmp_path / "missing.toml")]) == 2
    assert "does not exist" in capsys.readouterr().err
    missing_net = tmp_path / "net.toml"
    missing_net.write_text('net = "nowhere.net.xml"\n[vehicles]\nroutes = [["A", "B"]]\n[pedestrians]\nroutes = [["C", "D"]]\n')
    assert main(["compare", str(missing_net), "--out", str(tmp_path / "c")]) == 2
    assert "net file nowhere.net.xml does not exist" in capsys.readouterr().err
    result = subprocess.run([*CLI, "simulate", str(ROOT / "scenarios/crosswalk.toml"), "--policy", "polite"], capture_output=True, text=True)
    assert result.returncode == 2 and "invalid choice: 'polite'" in result.stderr and "Traceback" not in result.stderr


def test_simulate_prints_the_summary(tmp_path, capsys):
    assert main(["simulate", str(ROOT / "scenarios/crosswalk.toml"), "--policy", "always-yield", "--pedestrians", "assertive",
                 "--seed", "3", "--duration", "120", "--out", str(tmp_path), "--quiet"]) == 0
    out = capsys.readouterr().out
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert (summary["policy"], summary["pedestrian_policy"], summary["seed"], summary["sim_seconds"]) == ("always-yield", "assertive", 3, 120.0)
    assert f"games_played             {summary['games_played']}" in out
    for key in ("pedestrian_mean_waiting_s", "collisions_sumo", "collisions_sumo_moving", "collisions_vehicle_at_fault"):
        assert f"  {key:24s} {summary[key]}\n" in out  # both sides' delays and SUMO's contacts on the terminal


def test_compare_prints_a_table_and_writes_plots(tmp_path, capsys):
    args = ["compare", str(ROOT / "scenarios/crosswalk.toml"), "--policies", "chicken", "always-yield",
            "--pedestrians", "assertive", "--pedestrian-demand", "100", "400", "--seeds", "0", "1",
            "--duration", "120", "--jobs", "2", "--out", str(tmp_path), "--quiet"]
    assert main(args) == 0
    out = capsys.readouterr().out
    with open(tmp_path / "comparison.csv") as handle:
        table = list(csv.DictReader(handle))
    assert len(table) == 4 and {row["runs"] for row in table} == {"2"}
    assert {"vehicle_mean_delay_s_ci95_low", "collisions_per_1000_interactions_ci95_high"} <= set(table[0])
    assert "veh delay s" in out and "always-yield" in out and "±" in out
    for stem in ("pareto", "comparison", "vehicle_delay"):
        assert (tmp_path / f"{stem}.png").stat().st_size > 10_000 and (tmp_path / f"{stem}.svg").exists()
    assert "![pareto](pareto.png)" in (tmp_path / "report.md").read_text()
    summaries = sorted(tmp_path.glob("runs/*/summary.json"))
    assert [p.parent.name for p in summaries][:2] == ["always-yield__assertive__ped100__seed0", "always-yield__assertive__ped100__seed1"]
    assert len(summaries) == 8 and not list(tmp_path.glob("runs/*/decisions.csv*"))
    assert len(list(tmp_path.glob("runs/*/tripinfo.xml.gz"))) == 8  # a study's outputs are gzipped
    written = [p.stat().st_mtime_ns for p in summaries]
    assert main(args) == 0  # the same comparison again: every run is finished, none is redone
    assert [p.stat().st_mtime_ns for p in summaries] == written
    with open(tmp_path / "comparison.csv") as handle:
        assert list(csv.DictReader(handle)) == table


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_ctrl_c_or_sigterm_keeps_what_was_collected(tmp_path, signum):
    """SIGTERM (a cluster scheduler's) is Ctrl-C: SUMO is closed (its outputs whole XML), the summary says incomplete,
    and the decision rows still held (they are written 20,000 at a time) are written."""
    process = subprocess.Popen([*CLI, "simulate", str(ROOT / "scenarios/crosswalk.toml"), "--duration", "3600",
                                "--out", str(tmp_path)], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    os.set_blocking(process.stderr.fileno(), False)
    err, deadline = b"", time.monotonic() + 60
    # the signal once the bar shows 300 of the 3600 simulated seconds: well into the run (tens of vehicles through,
    # a few thousand decision rows held, none written yet) and seconds from its end however fast the machine
    while time.monotonic() < deadline and not any(int(n) >= 300 for n in re.findall(rb"(\d+)/3600 ", err)):
        err += process.stderr.read() or b""
        time.sleep(0.05)
    process.send_signal(signum)
    os.set_blocking(process.stderr.fileno(), True)
    out, rest = process.communicate(timeout=60)
    out, err = out.decode(), (err + rest).decode()
    assert process.returncode == 130 and "Traceback" not in err
    assert "sim s" in err  # the progress bar
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["complete"] is False and 300 <= summary["sim_seconds"] < 3600
    assert "INCOMPLETE" in out
    trips = ET.parse(tmp_path / "tripinfo.xml").getroot()  # closed by SUMO: parses
    assert len(list(trips.iter("tripinfo"))) >= summary["vehicles_completed"] > 0
    with open(tmp_path / "decisions.csv") as handle:
        assert len(list(csv.DictReader(handle))) > 100
    with open(tmp_path / "interactions.csv") as handle:
        assert len(list(csv.DictReader(handle))) == summary["interactions"] > 0


def test_simulate_without_decisions_writes_everything_else(tmp_path):
    args = ["simulate", str(ROOT / "scenarios/crosswalk.toml"), "--policy", "chicken", "--duration", "60", "--quiet"]
    assert main([*args, "--out", str(tmp_path / "with")]) == 0
    assert main([*args, "--out", str(tmp_path / "with"), "--no-decisions", "--overwrite"]) == 0  # again, into the same directory
    assert main([*args, "--out", str(tmp_path / "full")]) == 0
    assert not (tmp_path / "with" / "decisions.csv").exists()  # the first run's rows are not left behind
    same = lambda name: (tmp_path / "with" / name).read_text() == (tmp_path / "full" / name).read_text()
    assert same("interactions.csv") and same("agents.csv")  # not recording changes nothing else
    assert len((tmp_path / "full" / "decisions.csv").read_text().splitlines()) > 10


def test_ctrl_c_while_the_run_is_set_up_writes_an_incomplete_summary(tmp_path):
    """A Ctrl-C while the routes are written (a million people: about 5 s) stops before SUMO steps once."""
    scenario = tmp_path / "busy.toml"
    scenario.write_text((ROOT / "scenarios/crosswalk.toml").read_text().replace("per_hour = 200 ", "per_hour = 500000 "))
    command = [*CLI, "simulate", str(scenario), "--duration", "3600", "--out", str(tmp_path / "out")]
    returncode, err = interrupt_when_stderr_shows(command, b"sim s", settle_s=0.3)  # the bar shows before the set-up
    assert returncode == 130 and b"Traceback" not in err, err.decode()
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["complete"] is False and summary["sim_seconds"] == 0.0 and summary["vehicles_departed"] == 0


@pytest.mark.parametrize("flags, message", [
    (["--duration", "0.1"], "'duration_s' must be a whole number of steps of step_length_s = 0.5 s (at least one), got 0.1"),
    (["--duration", "60.2"], "'duration_s' must be a whole number of steps of step_length_s = 0.5 s (at least one), got 60.2"),
    (["--seed", "2147483648"], "scenario setting 'seed' must be an integer in [0, 2147483647], got 2147483648"),
    (["--seed", "-1"], "scenario setting 'seed' must be an integer in [0, 2147483647], got -1"),
])
def test_simulate_refuses_what_sumo_would_not_run_as_asked(tmp_path, capsys, flags, message):
    assert main(["simulate", str(ROOT / "scenarios/crosswalk.toml"), *flags, "--out", str(tmp_path / "o"), "--quiet"]) == 2
    error = capsys.readouterr().err
    assert error.count("\n") == 1 and message in error and not (tmp_path / "o").exists()


def test_simulate_refuses_to_overwrite_an_earlier_run(tmp_path, capsys):
    (tmp_path / "summary.json").write_text("{}")
    args = ["simulate", str(ROOT / "scenarios/crosswalk.toml"), "--duration", "1", "--out", str(tmp_path), "--quiet"]
    assert main(args) == 2
    error = capsys.readouterr().err
    assert error == f"chicken-traffic simulate: error: --out {tmp_path} holds files already (an earlier run?); give --overwrite " \
                    "to replace them, or another --out\n"
    assert (tmp_path / "summary.json").read_text() == "{}"  # untouched
    assert main([*args, "--overwrite"]) == 0
    assert json.loads((tmp_path / "summary.json").read_text())["sim_seconds"] == 1.0


def test_compare_refuses_a_seed_sumo_cannot_take(tmp_path, capsys):
    assert main(["compare", str(ROOT / "scenarios/crosswalk.toml"), "--policies", "chicken", "--seeds", "0", "2147483648",
                 "--duration", "10", "--out", str(tmp_path), "--quiet"]) == 2
    error = capsys.readouterr().err
    assert error == "chicken-traffic compare: error: scenario setting 'seed' must be an integer in [0, 2147483647], got 2147483648\n"


def test_a_net_with_a_nan_shape_is_one_line(tmp_path, capsys):
    from chicken_traffic.sumo.nets import resolve_net

    net = resolve_net("crosswalk").read_text()
    at = net.index('<lane id=":C_c0_0"')
    shape = net.index('shape="', at)
    bad = tmp_path / "bad.net.xml"
    bad.write_text(net[:shape] + 'shape="nan,nan nan,nan"' + net[net.index('"', shape + 7) + 1:])
    scenario = tmp_path / "bad.toml"
    scenario.write_text((ROOT / "scenarios/crosswalk.toml").read_text().replace('net = "crosswalk"', f'net = "{bad}"'))
    assert main(["simulate", str(scenario), "--duration", "10", "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert capsys.readouterr().err == (f"chicken-traffic simulate: error: net file {bad}: lane ':C_c0_0' has shape 'nan,nan nan,nan'; "
                                       "allowed: two or more finite x,y points separated by spaces\n")
