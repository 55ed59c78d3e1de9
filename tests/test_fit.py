"""The fit: likelihood, maximum, profile interval, no-signal verdict, the paper's filtering, inputs."""

from __future__ import annotations

import json
import math
import re
import sys

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from chicken_traffic.cli import main
from chicken_traffic.controller import ChickenController
from chicken_traffic.curves import diagonal_yield_prob
from chicken_traffic.errors import ChickenInputError
from chicken_traffic.solver import solve
from chicken_traffic.fit import (
    CHI2_1DOF_95,
    PAPER_CANDIDATES,
    BoxCounts,
    filter_observations,
    fit_observations,
    fitted_state,
    fit_report,
    fit_u_crash,
    log_likelihood,
    log_likelihoods,
    observations_from_columns,
    read_observations,
)

from interrupt import interrupt_when_stderr_shows


def model_draws(u_crash: float, count: int, seed: int, far: int = 25) -> tuple[np.ndarray, np.ndarray]:
    """States n uniform in 2..far and actions drawn from the symmetric game's yield probability."""
    rng = np.random.default_rng(seed)
    boxes = rng.integers(2, far + 1, size=count)
    return boxes, rng.random(count) < diagonal_yield_prob(u_crash, boxes)


def test_log_likelihood_is_the_bernoulli_sum_over_observations():
    boxes, slow = model_draws(3.0, 500, seed=1)
    p = diagonal_yield_prob(10.0, boxes)
    direct = sum(math.log(q) if s else math.log(1 - q) for q, s in zip(p, slow))
    assert log_likelihood(10.0, BoxCounts.of(boxes, slow)) == pytest.approx(direct, rel=1e-12)


def test_log_likelihoods_of_a_grid_are_each_penalty_summed_over_its_own_full_table():
    """A second path: the Bernoulli sum read off each penalty's full yield_prob table, one by one."""
    boxes, slow = model_draws(3.0, 300, seed=4)
    grid = [0.7, 3.0, 55.0, 1e4]  # at 0.7 s nobody yields at odd boxes: p = 0, floored at 1e-12
    tables = [np.clip(solve(u, int(boxes.max()) + 1).yield_prob[boxes, boxes, 0], 1e-12, 1 - 1e-12) for u in grid]
    expected = [sum(math.log(q) if s else math.log1p(-q) for q, s in zip(p, slow)) for p in tables]
    np.testing.assert_allclose(log_likelihoods(grid, BoxCounts.of(boxes, slow)), expected, rtol=1e-12)


def test_fit_finds_the_maximum_and_the_interval_where_the_likelihood_drops_by_half_the_chi_square_quantile():
    boxes, slow = model_draws(3.0, 4000, seed=2)
    result = fit_u_crash(boxes, slow)
    counts = BoxCounts.of(boxes, slow)
    assert result.status == "fitted" and result.signal
    assert result.ci95[0] < 3.0 < result.ci95[1]
    assert result.ci95[0] < result.u_crash_mle < result.ci95[1]
    assert result.log_likelihood >= result.profile_log_likelihood.max() - 1e-9
    for u in (result.u_crash_mle * 0.97, result.u_crash_mle * 1.03):
        assert log_likelihood(u, counts) <= result.log_likelihood + 1e-9
    for end in result.ci95:
        assert log_likelihood(end, counts) == pytest.approx(result.log_likelihood - CHI2_1DOF_95 / 2, abs=0.02)
    assert set(result.candidates) == set(PAPER_CANDIDATES)
    assert result.candidates[3.0] > result.candidates[100.0]
    assert result.n_observations == 4000


def test_more_data_narrows_the_interval():
    narrow = fit_u_crash(*model_draws(10.0, 8000, seed=3))
    wide = fit_u_crash(*model_draws(10.0, 800, seed=3))
    assert narrow.ci95[1] / narrow.ci95[0] < wide.ci95[1] / wide.ci95[0]


@pytest.mark.parametrize("p_slow", [0.5, 0.6, 0.2])
def test_random_actions_have_no_signal(p_slow):
    rng = np.random.default_rng(4)
    boxes = rng.integers(2, 26, size=3000)
    result = fit_u_crash(boxes, rng.random(3000) < p_slow)
    report = fit_report(result)
    assert result.status == "no-signal" and not result.signal
    assert report["u_crash_best"] is None and report["u_crash_ci95"] == [None, None]
    assert report["likelihood_ratio_vs_constant"] < CHI2_1DOF_95


def test_all_fast_or_all_slow_fits_without_warnings_and_says_no_signal():
    boxes = np.arange(2, 30).repeat(10)
    for slow in (np.zeros(len(boxes), bool), np.ones(len(boxes), bool)):
        result = fit_u_crash(boxes, slow)
        assert result.status == "no-signal" and np.isfinite(result.log_likelihood)


def test_an_interval_reaching_the_search_bound_is_reported_open():
    boxes, slow = model_draws(1e4, 300, seed=5, far=8)  # 1e3..1e6 are indistinguishable this close
    result = fit_u_crash(boxes, slow, {"u_bounds": (0.6, 1e6)})
    assert result.upper_open
    report = fit_report(result)
    assert report["u_crash_ci95"][1] is None


def test_fit_rejects_bad_input():
    with pytest.raises(ChickenInputError, match="no observations"):
        fit_u_crash(np.zeros(0, int), np.zeros(0, bool))
    with pytest.raises(ChickenInputError, match="n >= 2"):
        fit_u_crash(np.array([1, 2]), np.array([True, False]))
    with pytest.raises(ChickenInputError, match="u_bounds"):
        fit_u_crash(np.array([2, 3]), np.array([True, False]), {"u_bounds": (0.1, 10)})
    with pytest.raises(ChickenInputError, match="unknown fit setting"):
        fit_u_crash(np.array([2, 3]), np.array([True, False]), {"bounds": (1, 10)})


def crossing_rows(distances, actions, interesting, subject="a", crossing=1, period=0.5):
    return {
        "subject": [subject] * len(distances),
        "crossing": [crossing] * len(distances),
        "time_s": [period * i for i in range(len(distances))],
        "pedestrian_distance_m": list(distances),
        "pedestrian_action": list(actions),
        "interesting": list(interesting),
    }


def test_filtering_drops_the_first_two_metres_repeats_in_the_final_box_and_uninteresting_states():
    # 7.0 m down to 0.6 m in 0.4 m steps, then three more rows waiting in the final box (box 3)
    distances = [7.0 - 0.4 * i for i in range(17)] + [0.6, 0.6, 0.6]
    interesting = ["true"] * len(distances)
    interesting[10] = "false"
    rows = crossing_rows(distances, ["FAST"] * 16 + ["SLOW"] * 4, interesting)
    kept, counts = filter_observations(observations_from_columns(rows))
    assert counts["first_2m"] == 5  # 7.0, 6.6, 6.2, 5.8, 5.4 are within 2 m of the start
    assert counts["final_box_repeats"] == 3
    assert counts["not_interesting"] == 1
    assert counts["no_prediction"] == 0 and counts["kept"] == len(kept) == 11
    assert kept.pedestrian_distance_m.max() == pytest.approx(5.0)
    assert np.sum(kept.pedestrian_boxes == 3) == 1


@given(st.lists(st.tuples(st.integers(0, 3), st.floats(0.0, 9.0), st.booleans(), st.booleans()), min_size=1, max_size=60))
def test_filter_counts_add_up_to_the_recorded_rows(rows):
    columns = {
        "subject": ["s"] * len(rows), "crossing": [r[0] for r in rows], "time_s": list(range(len(rows))),
        "pedestrian_distance_m": [r[1] for r in rows], "interesting": [r[2] for r in rows],
        "pedestrian_action": ["SLOW" if r[3] else "FAST" for r in rows],
    }
    kept, counts = filter_observations(observations_from_columns(columns))
    removed = sum(v for k, v in counts.items() if k not in ("recorded", "kept"))
    assert counts["recorded"] == len(rows) and removed + counts["kept"] == len(rows)
    assert np.all(kept.interesting) and np.all(kept.pedestrian_boxes >= 2)


def test_raw_tracks_get_the_controllers_interesting_flag_and_actions_inferred_from_speed():
    # pedestrian at 0.4 m/s (FAST) except two periods at 0.2 m/s (SLOW); vehicle 0.2 m/s
    speeds = [0.4] * 6 + [0.2, 0.2] + [0.4] * 6
    pedestrian = np.concatenate([[6.0], 6.0 - np.cumsum(np.array(speeds) * 0.5)])
    vehicle = 3.1 - 0.1 * np.arange(len(pedestrian))
    rows = {"subject": ["x"] * len(pedestrian), "crossing": [0] * len(pedestrian), "time": list(0.5 * np.arange(len(pedestrian))),
            "pedestrian_distance_m": list(pedestrian), "vehicle_distance_m": list(vehicle)}
    observations = observations_from_columns(rows)
    expected = ChickenController().decide_distances(vehicle, pedestrian)
    assert np.array_equal(observations.interesting, expected.interesting)
    assert observations.interesting.any() and not observations.interesting.all()
    assert list(observations.slow[:-1]) == [s < 0.3 for s in speeds]
    assert list(observations.action_known) == [True] * len(speeds) + [False]


@pytest.mark.parametrize("change, message", [
    ({"pedestrian_action": ["WALK"] * 3}, "pedestrian_action, row 1"),
    ({"pedestrian_distance_m": ["1", "x", "2"]}, "pedestrian_distance_m, row 2"),
    ({"interesting": ["maybe"] * 3}, "interesting, row 1"),
    ({"time_s": None}, "subject, crossing and time_s"),
])
def test_bad_columns_are_named(change, message):
    rows = crossing_rows([3.0, 2.0, 1.0], ["FAST"] * 3, ["true"] * 3)
    for key, value in change.items():
        if value is None:
            del rows[key]
        else:
            rows[key] = value
    with pytest.raises(ChickenInputError, match=message):
        observations_from_columns(rows)


def test_fit_command_writes_report_figures_and_tables(tmp_path, capsys):
    boxes, slow = model_draws(3.0, 2000, seed=6)
    data = tmp_path / "obs.csv"
    lines = ["subject,crossing,time_s,pedestrian_boxes,pedestrian_action,interesting"]
    lines += [f"s{i % 27},{i},0.0,{b},{'SLOW' if s else 'FAST'},1" for i, (b, s) in enumerate(zip(boxes, slow))]
    data.write_text("\n".join(lines) + "\n")
    assert main(["fit", str(data), "--out", str(tmp_path / "fit"), "--skip-first-m", "0"]) == 0
    report = json.loads((tmp_path / "fit" / "report.json").read_text())
    assert report["complete"] and report["status"] == "fitted" and report["n_observations"] == 2000
    assert len(report["u_crash_ci95"]) == 2 and report["u_crash_ci95"][0] < 3 < report["u_crash_ci95"][1]
    assert report["u_crash_ci95"][0] < report["u_crash_best"] < report["u_crash_ci95"][1]
    assert set(report["candidates_log_likelihood"]) == {"2", "3", "10", "100", "1000", "10000", "1e+06"}
    for stem in ("fig7_yield_probability", "fig8_reach_without_yield"):
        assert (tmp_path / "fit" / f"{stem}.png").stat().st_size > 1000
        assert (tmp_path / "fit" / f"{stem}.svg").read_text().lstrip().startswith("<?xml")
    table = (tmp_path / "fit" / "yield_by_distance.csv").read_text().splitlines()
    assert table[0].startswith("boxes,distance_m,n,slow,yield_prob") and len(table) == 1 + len(set(boxes))
    assert "fitted: U_crash" in capsys.readouterr().out


def test_fit_figures_put_legends_beside_the_axes_and_draw_the_best_fit_in_its_own_colour_with_its_interval(tmp_path, monkeypatch):
    from matplotlib.colors import to_rgb
    from matplotlib.font_manager import FontProperties

    from chicken_traffic import plotting
    from chicken_traffic.fit import plot_fit, yield_table

    figures = []
    monkeypatch.setattr(plotting, "save_figure", lambda figure, stem: figures.append(figure) or [stem])
    boxes, slow = model_draws(3.0, 2000, seed=6)
    result = fit_u_crash(boxes, slow)
    plot_fit(result, yield_table(result), tmp_path)
    assert len(figures) == 2
    for figure in figures:
        axes = figure.axes[0]
        legend = axes.get_legend()
        figure.canvas.draw()
        assert legend.get_window_extent().x0 >= axes.get_window_extent().x1  # beside the axes, over no curve
        assert min(text.get_fontsize() for text in legend.get_texts()) >= FontProperties(size="small").get_size_in_points()
        best = next(line for line in axes.get_lines() if line.get_label().startswith("best fit"))
        candidates = [line for line in axes.get_lines() if line.get_label().startswith("$U_{crash}$")]
        distance = lambda a, b: math.dist(to_rgb(a), to_rgb(b))
        assert all(distance(best.get_color(), line.get_color()) > 0.3 for line in candidates)
        band = next(c for c in axes.collections if c.get_label().startswith("95% interval"))
        x, y = band.get_paths()[0].vertices.T
        for xi, yi in zip(best.get_xdata(), best.get_ydata()):
            at = y[np.isclose(x, xi)]
            assert at.min() - 1e-9 <= yi <= at.max() + 1e-9  # the best fit lies inside its interval's band
    assert len([line for line in figures[0].axes[0].get_lines() if line.get_label().startswith("$U_{crash}$")]) == len(PAPER_CANDIDATES)
    # Fig. 7's band spans at least the model curves of the interval's two ends
    x, y = next(c for c in figures[0].axes[0].collections if c.get_label().startswith("95% interval")).get_paths()[0].vertices.T
    states = np.arange(2, int(boxes.max()) + 1)
    ends = np.array([diagonal_yield_prob(u, states) for u in result.ci95])
    for n, low, high in zip(states, ends.min(axis=0), ends.max(axis=0)):
        at = y[np.isclose(x, n * 0.2)]
        assert at.min() <= low + 1e-9 and at.max() >= high - 1e-9
    assert np.ptp(ends, axis=0).max() > 0.01  # the interval is wide enough to see


@pytest.mark.parametrize("args, message", [
    (["fit", "missing.csv", "--out", "o"], "missing.csv"),
    (["fit", "data.txt", "--out", "o"], "unknown data format .txt"),
    (["fit", "empty.csv", "--out", "o"], "empty file"),
])
def test_fit_command_bad_input_is_one_line_and_exit_2(tmp_path, monkeypatch, capsys, args, message):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "data.txt").write_text("x\n")
    (tmp_path / "empty.csv").write_text("")
    assert main(args) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_parquet_and_csv_give_the_same_observations(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    rows = crossing_rows([6.0 - 0.2 * i for i in range(25)], ["FAST", "SLOW"] * 12 + ["FAST"], ["1"] * 25)
    (tmp_path / "a.csv").write_text("\n".join([",".join(rows)] + [",".join(str(v) for v in r) for r in zip(*rows.values())]) + "\n")
    typed = {**rows, "interesting": [True] * 25}
    pq.write_table(pa.table(typed), tmp_path / "a.parquet")
    from_csv, from_parquet = read_observations(tmp_path / "a.csv"), read_observations(tmp_path / "a.parquet")
    assert np.array_equal(from_csv.slow, from_parquet.slow) and np.allclose(from_csv.pedestrian_distance_m, from_parquet.pedestrian_distance_m)
    assert fit_observations(from_csv)[1] == fit_observations(from_parquet)[1]


def test_game_state_fits_at_the_state_the_controller_played(tmp_path):
    rows = crossing_rows([3.0, 2.6, 2.2, 1.8], ["FAST", "FAST", "SLOW", "SLOW"], ["1"] * 4)
    rows["vehicle_boxes"] = [9, 8, 3, 1]
    observations = observations_from_columns(rows)
    assert list(fitted_state(observations, "pedestrian")) == [15, 13, 11, 9]
    assert list(fitted_state(observations, "game")) == [9, 8, 3, 2]
    rows["game_boxes"] = [7, 7, 7, 7]
    assert list(fitted_state(observations_from_columns(rows), "game")) == [7, 7, 7, 7]


def test_fit_command_without_plots_writes_numbers_only(tmp_path):
    boxes, slow = model_draws(10.0, 500, seed=7)
    data = tmp_path / "obs.csv"
    data.write_text("subject,crossing,time_s,pedestrian_boxes,pedestrian_action,interesting\n"
                    + "".join(f"s,{i},0,{b},{'SLOW' if s else 'FAST'},true\n" for i, (b, s) in enumerate(zip(boxes, slow))))
    assert main(["fit", str(data), "--out", str(tmp_path / "o"), "--no-plots", "--skip-first-m", "0", "--state", "game"]) == 2
    assert main(["fit", str(data), "--out", str(tmp_path / "o"), "--no-plots", "--skip-first-m", "0"]) == 0
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == ["profile_likelihood.csv", "report.json", "yield_by_distance.csv"]


def test_ctrl_c_during_the_fit_leaves_an_incomplete_report_with_the_filter_counts(tmp_path):
    rng = np.random.default_rng(8)
    data = tmp_path / "far.csv"  # states up to 2000 boxes: each penalty tried solves a large table
    data.write_text("subject,crossing,time_s,pedestrian_boxes,pedestrian_action,interesting\n"
                    + "".join(f"s,{i},0,{n},{'SLOW' if rng.random() < 0.3 else 'FAST'},1\n" for i, n in enumerate(rng.integers(2, 2001, 300))))
    command = [sys.executable, "-m", "chicken_traffic.cli", "fit", str(data), "--out", str(tmp_path / "fit"), "--skip-first-m", "0"]
    returncode, err = interrupt_when_stderr_shows(command, b"likelihood grid")  # the progress bar: the loop runs
    assert returncode == 130, err.decode()
    report = json.loads((tmp_path / "fit" / "report.json").read_text())
    assert report["complete"] is False and report["filter_counts"]["kept"] == 300


def test_json_report_takes_numpy_scalars_and_arrays_anywhere(tmp_path):
    """np.bool_ is no bool to json (the traceback a misspelt column's fit ended in); each is written as its value."""
    from chicken_traffic.fit import write_json

    data = {"flag": np.bool_(True), "count": np.int64(7), "share": np.float32(0.25), "nested": [{"open": np.array([np.True_, False])}],
            "grid": np.arange(3)}
    write_json(tmp_path / "r.json", data)
    assert json.loads((tmp_path / "r.json").read_text()) == {"flag": True, "count": 7, "share": 0.25, "nested": [{"open": [True, False]}],
                                                             "grid": [0, 1, 2]}
    with pytest.raises(TypeError, match="set is not JSON serializable"):
        write_json(tmp_path / "r.json", {"what": {1, 2}})


def synth_file(tmp_path, capsys):
    """The issue's small synth file: 5 subjects x 5 crossings, seed 2."""
    assert main(["synth", "--subjects", "5", "--crossings", "5", "--seed", "2", "--out", str(tmp_path / "s.csv")]) == 0
    capsys.readouterr()
    return (tmp_path / "s.csv").read_text()


def test_a_misspelt_column_is_one_warning_line_and_recorded_in_the_report(tmp_path, capsys):
    text = synth_file(tmp_path, capsys)
    (tmp_path / "typo.csv").write_text(text.replace("pedestrian_action", "pedestrain_action", 1))
    assert main(["fit", str(tmp_path / "typo.csv"), "--out", str(tmp_path / "fit"), "--no-plots"]) == 0
    warnings = [line for line in capsys.readouterr().err.splitlines() if "warning" in line]
    assert len(warnings) == 1 and warnings[0].startswith(f"chicken-traffic fit: warning: {tmp_path / 'typo.csv'}: unknown column(s) "
                                                         "'pedestrain_action' (did you mean pedestrian_action?), ignored; the fit reads ")
    report = json.loads((tmp_path / "fit" / "report.json").read_text())
    assert report["unknown_columns"] == ["pedestrain_action"] and report["complete"]
    assert main(["fit", str(tmp_path / "s.csv"), "--out", str(tmp_path / "fit"), "--no-plots"]) == 0
    assert json.loads((tmp_path / "fit" / "report.json").read_text())["unknown_columns"] == []
    assert "warning" not in capsys.readouterr().err


def test_no_signal_is_said_once(tmp_path, capsys):
    rng = np.random.default_rng(3)
    data = tmp_path / "coin.csv"  # actions independent of the state: no signal
    data.write_text("subject,crossing,time_s,pedestrian_boxes,pedestrian_action,interesting\n"
                    + "".join(f"s,{i},0,{rng.integers(2, 20)},{rng.choice(['SLOW', 'FAST'])},true\n" for i in range(300)))
    assert main(["fit", str(data), "--out", str(tmp_path / "o"), "--no-plots", "--skip-first-m", "0"]) == 0
    verdict = capsys.readouterr().out.splitlines()[0]
    assert verdict.startswith("no-signal: the best penalty (") and "no signal" not in verdict


def one_error_line(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    return err.strip()


def test_fit_out_that_cannot_be_a_directory_is_refused_before_the_fit(tmp_path, capsys):
    """Before: a 3,000-box fit ran to its end, then failed to write."""
    data = tmp_path / "far.csv"
    data.write_text("subject,crossing,time_s,pedestrian_boxes,pedestrian_action,interesting\n"
                    + "".join(f"s,{i},0,{3000 - i},{'SLOW' if i % 3 else 'FAST'},true\n" for i in range(200)))
    (tmp_path / "taken").write_text("a file")
    err = one_error_line(capsys, ["fit", str(data), "--out", str(tmp_path / "taken"), "--no-plots", "--skip-first-m", "0"])
    assert err == f"chicken-traffic fit: error: --out {tmp_path / 'taken'} is a file; --out names the output directory"
    err = one_error_line(capsys, ["fit", str(data), "--out", str(tmp_path / "taken" / "sub"), "--no-plots", "--skip-first-m", "0"])
    assert str(tmp_path / "taken") in err


@pytest.mark.parametrize("boxes, u_bounds, message", [
    (10_000_000, ["0.6", "1e6"], r"states must be n <= 20000 boxes, the decision module's horizon \(max_boxes\), got 10000000 on 1 row\(s\)"),
    (20_001, ["0.6", "1e6"], r"states must be n <= 20000 boxes, .* got 20001 on 1 row\(s\)"),
    (30, ["0.6", "1e400"], r"fit setting 'u_bounds' must be a pair \[low, high\] of numbers in \(0.5, 1e\+300\] s with low < high, got \(0.6, inf\)"),
    (30, ["0.5", "10"], r"fit setting 'u_bounds' must be a pair \[low, high\] of numbers in \(0.5, 1e\+300\] s with low < high, got \(0.5, 10.0\)"),
])
def test_fit_states_and_bounds_out_of_range_are_one_line_naming_value_and_range(tmp_path, capsys, boxes, u_bounds, message):
    data = tmp_path / "far.csv"
    data.write_text("subject,crossing,time_s,pedestrian_boxes,pedestrian_action,interesting\n"
                    f"s,1,0,{boxes},SLOW,true\ns,2,0,30,FAST,true\n")
    err = one_error_line(capsys, ["fit", str(data), "--out", str(tmp_path / "o"), "--no-plots", "--skip-first-m", "0", "--u-bounds", *u_bounds])
    assert re.search(message, err)
