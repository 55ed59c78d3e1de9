import csv
import json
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
