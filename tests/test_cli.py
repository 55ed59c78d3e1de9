import csv
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from chicken_traffic import Solution, solve
from chicken_traffic.cli import main
from chicken_traffic.curves import model_curves, reach_without_yield


def run_cli(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_solve_json_is_the_diagonal(capsys, tmp_path):
    code, out, _ = run_cli(capsys, "solve", "--u-crash", "3", "--size", "12", "--json", "--out", str(tmp_path / "t.npz"))
    assert code == 0
    report = json.loads(out)
    probs, values = solve(3.0, size=12).diagonal()
    assert [row["n"] for row in report["diagonal"]] == list(range(2, 12))
    assert [row["yield_prob_y"] for row in report["diagonal"]] == pytest.approx(list(probs[2:, 0]))
    assert [row["value_x"] for row in report["diagonal"]] == pytest.approx(list(values[2:, 1]))
    assert Solution.load(tmp_path / "t.npz").size == 12


def test_solve_table_with_unequal_penalties(capsys):
    code, out, _ = run_cli(capsys, "solve", "--u-crash", "3", "100", "--size", "6")
    assert code == 0 and "(3.0, 100.0)" in out and len(out.splitlines()) == 2 + 4


def test_decide_prints_the_decision(capsys):
    code, out, _ = run_cli(capsys, "decide", "--vehicle", "0,0", "--path", "0,0", "10,0", "--pedestrian", "2,-4", "--velocity", "0,0.4")
    decision = json.loads(out)
    assert code == 0 and decision["interesting"] and decision["conflict_point"] == [2.0, 0.0]
    assert decision["action"] in ("FAST", "SLOW")


def test_decide_accepts_other_settings(capsys):
    code, out, _ = run_cli(capsys, "decide", "--vehicle", "0,0", "--path", "0,0", "10,0", "--pedestrian", "2,-4.5",
                           "--velocity", "0,0.4", "--set", "pass_time=2")
    assert code == 0 and json.loads(out)["interesting"]  # 1.25 s apart: a game only with the wider pass time


def test_curve_writes_figures_and_numbers(capsys, tmp_path):
    code, out, _ = run_cli(capsys, "curve", "--u-crash", "3", "100", "--out", str(tmp_path))
    assert code == 0
    for name in ("yield_probability", "reach_without_yield"):
        assert (tmp_path / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert b"<svg" in (tmp_path / f"{name}.svg").read_bytes()[:500]
    with (tmp_path / "model_curves.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert {row["u_crash"] for row in rows} == {"3", "100"}
    at_3 = [row for row in rows if row["u_crash"] == "3"]
    assert float(at_3[0]["distance_m"]) == pytest.approx(4.0) and float(at_3[-1]["distance_m"]) == pytest.approx(0.4)
    assert float(at_3[-1]["yield_prob"]) == pytest.approx(solve(3.0, size=3).yield_prob[2, 2, 0], abs=1e-6)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["solve", "--size", "x"], "--size"),
        (["solve", "--size", "2"], "size"),
        (["solve", "--u-crash", "-1"], "u_crash"),
        (["solve", "--u-crash", "1", "2", "3"], "u_crash"),
        (["decide", "--vehicle", "0,0", "--path", "0,0", "--pedestrian", "1,1", "--velocity", "0,1"], "at least 2"),
        (["decide", "--vehicle", "nan,0", "--path", "0,0", "1,0", "--pedestrian", "1,1", "--velocity", "0,1"], "vehicle position"),
        (["decide", "--vehicle", "0", "--path", "0,0", "1,0", "--pedestrian", "1,1", "--velocity", "0,1"], "X,Y"),
        (["decide", "--vehicle", "0,0", "--path", "0,0", "1,0", "--pedestrian", "1,1", "--velocity", "0,1", "--set", "wings=2"], "wings"),
        (["curve", "--max-distance", "0.1"], "--max-distance"),
        (["curve", "--u-crash", "0"], "u_crash"),
        (["fly"], "invalid choice"),
    ],
)
def test_bad_arguments_give_one_line_and_exit_2(capsys, argv, message):
    try:
        code = main(argv)
    except SystemExit as exit_:  # argparse's own checks exit from inside parse_args
        code = exit_.code
    _, err = capsys.readouterr()
    assert code == 2
    assert message in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_console_script_runs_and_bad_input_exits_2():
    script = Path(sys.executable).with_name("chicken-traffic")
    help_run = subprocess.run([str(script), "--help"], capture_output=True, text=True)
    assert help_run.returncode == 0 and "solve" in help_run.stdout and "decide" in help_run.stdout
    bad = subprocess.run([sys.executable, "-m", "chicken_traffic.cli", "solve", "--u-time", "0"], capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "u_time" in bad.stderr


def test_reach_without_yield_is_the_product_of_earlier_fast_choices():
    p = np.array([0.1, 0.5, 0.2])
    np.testing.assert_allclose(reach_without_yield(p), [1.0, 0.9, 0.45])


def test_model_curves_read_the_diagonal():
    curve = model_curves(10.0, max_distance=2.0, pedestrian_box=0.2)
    np.testing.assert_array_equal(curve["boxes"], np.arange(10, 1, -1))
    np.testing.assert_allclose(curve["yield_prob"], solve(10.0, size=11).diagonal()[0][10:1:-1, 0])
    assert np.all(np.diff(curve["reach_without_yield"]) <= 0)


def test_help_texts_print_a_plain_percent_sign(capsys):
    for command in ("fit", "compare", "sweep"):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        assert "95% interval" in capsys.readouterr().out


# --version, and a missing optional dependency named with the extra that installs it

ROOT = Path(__file__).resolve().parents[1]

BLOCKING_RUNNER = """
import runpy, sys

class Missing:
    '''Finds nothing under {blocked!r}: imports of it fail as they do when it is not installed.'''
    def find_spec(self, name, path=None, target=None):
        if name == {blocked!r} or name.startswith({blocked!r} + "."):
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)

sys.meta_path.insert(0, Missing())
sys.argv = [{target!r}, *{args!r}]
runpy.{run}({target!r}, run_name="__main__")
"""


def run_without(blocked: str, target: str, *args: str, run: str = "run_module") -> subprocess.CompletedProcess:
    """``target`` (a module run as ``python -m``, or a script with ``run="run_path"``) in a fresh interpreter
    where ``blocked`` cannot be imported."""
    code = BLOCKING_RUNNER.format(blocked=blocked, target=target, args=list(args), run=run)
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)


def pyproject() -> dict:
    import tomllib

    return tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_version_is_the_one_in_pyproject():
    script = Path(sys.executable).with_name("chicken-traffic")
    run = subprocess.run([str(script), "--version"], capture_output=True, text=True)
    assert run.returncode == 0
    assert run.stdout == f"chicken-traffic {pyproject()['project']['version']}\n"


@pytest.mark.parametrize(
    "blocked, argv, extra",
    [
        ("matplotlib", ["curve", "--out", "{tmp}"], "plot"),
        ("libsumo", ["simulate", "scenarios/crosswalk.toml", "--duration", "5", "--quiet", "--out", "{tmp}"], "sumo"),
    ],
)
def test_a_missing_extra_is_one_line_naming_it(tmp_path, blocked, argv, extra):
    run = run_without(blocked, "chicken_traffic.cli", *(arg.format(tmp=tmp_path) for arg in argv))
    assert run.returncode == 2
    assert run.stderr == (f"chicken-traffic {argv[0]}: error: {blocked} is not installed; "
                          f"install it with pip install 'chicken-traffic[{extra}]'\n")


@pytest.mark.parametrize(
    "blocked, script, args, extra",
    [
        ("gymnasium", "examples/highway_rollout.py", ["--episodes", "1", "--out", "{tmp}"], "highway"),
        ("nashpy", "benchmarks/bench_solver.py", [], "dev"),
    ],
)
def test_scripts_name_the_extra_they_miss(tmp_path, blocked, script, args, extra):
    run = run_without(blocked, script, *(arg.format(tmp=tmp_path) for arg in args), run="run_path")
    assert run.returncode == 2
    assert run.stderr == (f"{Path(script).name}: error: {blocked} is not installed; "
                          f"install it with pip install 'chicken-traffic[{extra}]'\n")


def test_a_missing_module_of_the_package_itself_is_not_passed_off_as_an_extra(tmp_path):
    run = run_without("chicken_traffic.plotting", "chicken_traffic.cli", "curve", "--out", str(tmp_path))
    assert run.returncode == 1
    assert "Traceback" in run.stderr and "ModuleNotFoundError" in run.stderr and "pip install" not in run.stderr


def test_each_optional_module_comes_with_the_extra_named_for_it():
    from importlib.metadata import packages_distributions, requires

    from chicken_traffic.cli import OPTIONAL_MODULES

    def name(requirement: str) -> str:
        return re.split(r"[\s\[<>=!~;(]", requirement, maxsplit=1)[0].lower().replace("_", "-")

    extras = {extra: {name(r) for r in listed} for extra, listed in pyproject()["project"]["optional-dependencies"].items()
              if extra != "all"}
    listed_anywhere = set().union(*extras.values())
    providers = packages_distributions()
    for module, extra in OPTIONAL_MODULES.items():
        distributions = {name(d) for d in providers[module]}  # the [all,dev] test environment has every extra
        if distributions & listed_anywhere:  # named in pyproject: its extra is the one (or one of those) naming it
            assert distributions & extras[extra], (module, extra)
        else:  # a dependency of what the extra names (Pillow of matplotlib, distributed of dask[distributed])
            pulled_in = {name(r) for listed in extras[extra] for r in requires(listed) or ()}
            assert distributions & pulled_in, (module, extra)
    assert "numpy" not in OPTIONAL_MODULES  # the core's one dependency is never optional


def test_solve_out_creates_its_directory(capsys, tmp_path):
    code, _, _ = run_cli(capsys, "solve", "--u-crash", "3", "--size", "5", "--out", str(tmp_path / "results" / "t.npz"))
    assert code == 0 and Solution.load(tmp_path / "results" / "t.npz").yield_prob[2, 2, 0] == pytest.approx(5 / 11)


def one_error_line(capsys, *argv: str) -> str:
    """The one stderr line of a refused command (exit code 2, nothing else on stderr)."""
    try:
        code = main(list(argv))
    except SystemExit as exit_:  # argparse's own checks
        code = exit_.code
    err = capsys.readouterr().err
    assert code == 2 and len(err.splitlines()) == 1 and "Traceback" not in err, err
    return err


@pytest.mark.parametrize(
    "argv, named",
    [
        (["solve", "--u-crash", "1.7e308"], r"u_crash must be a number in \(0, 1e\+300\], got 1.7e\+308"),
        (["solve", "--u-crash", "3", "1e400"], r"u_crash\[1\] \(player X\) must be a number in \(0, 1e\+300\], got inf"),
        (["solve", "--u-time", "1e301"], r"u_time must be a number in \(0, 1e\+300\], got 1e\+301"),
        (["solve", "--size", "1000000000000"], r"size 1000000000000: 2\.96e\+05 GB for solving 1 game .*; allowed here: size 3 to \d+$"),
        (["decide", "--vehicle", "0,0", "--path", "0,0", "10,0", "--pedestrian", "2,-4", "--velocity", "0,0.4",
          "--set", "vehicle_box=1e-300"], r"controller setting 'vehicle_box' must be a number in \[1e-06, 1e\+07\] m, got 1e-300"),
        (["decide", "--vehicle", "0,0", "--path", "0,0", "10,0", "--pedestrian", "2,-4", "--velocity", "0,0.4",
          "--u-crash", "1.7e308"], r"controller setting 'u_crash' must be a number in \(0, 1e\+300\] s, got 1.7e\+308"),
    ],
)
def test_numbers_out_of_range_are_one_line_naming_value_and_range(capsys, argv, named):
    assert re.search(named, one_error_line(capsys, *argv).strip())


def test_solve_out_takes_only_an_npz_name(capsys, tmp_path):
    err = one_error_line(capsys, "solve", "--size", "5", "--out", str(tmp_path / "t.txt"))
    assert f"{tmp_path / 't.txt'}: a solution table is a numpy .npz archive; the file name must end in .npz" in err
    assert not list(tmp_path.iterdir())  # neither t.txt nor numpy's t.txt.npz


def test_solve_out_too_large_for_memory_is_refused_before_the_solve(capsys, tmp_path):
    """Solving 1e7 rows takes minutes; the refusal comes at once, from the bytes the saved table needs."""
    err = one_error_line(capsys, "solve", "--size", "10000000", "--out", str(tmp_path / "t.npz"))
    assert re.search(r"size 10000000: 3\.2e\+06 GB for the full tables \(32 bytes per state\), .*allowed here: size 3 to \d+$", err.strip())
    assert not list(tmp_path.iterdir())


def test_a_reader_that_stops_early_ends_the_command_quietly():
    """``solve ... | head``: the pipe closes under a 98 KB table (more than a pipe holds). The command
    must end as one killed by SIGPIPE does (141, nothing on stderr), not print 'error: Broken pipe'."""
    command = [sys.executable, "-m", "chicken_traffic.cli", "solve", "--u-crash", "3", "100", "--size", "2000"]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert process.stdout.readline().startswith(b"U_crash")
    process.stdout.close()
    stderr = process.stderr.read()
    assert process.wait(timeout=60) == 141
    assert stderr == b""


@pytest.mark.parametrize("argv, named", [
    (["--max-distance", "0.1"], r"--max-distance must be a number in \[0.4, 200\] m \(2 to 1000 boxes of 0.2 m\), got 0.1$"),
    (["--max-distance", "nan"], r"--max-distance must be a number in \[0.4, 200\] m .*, got nan$"),
    (["--pedestrian-box", "1e-320"], r"--pedestrian-box must be a number in \[1e-06, 1e\+07\] m, got 1e-320$"),
])
def test_curve_ranges_are_one_line_naming_value_and_range(capsys, tmp_path, argv, named):
    assert re.search(named, one_error_line(capsys, "curve", "--u-crash", "10", "--out", str(tmp_path / "c"), *argv).strip())
    assert not (tmp_path / "c").exists()
