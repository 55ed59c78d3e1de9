"""The simulated experiment: layout, speeds, decision period, experimenter feedback, outputs."""

from __future__ import annotations

import csv
import json
import re
import sys

import numpy as np
import pytest

from chicken_traffic import solve
from chicken_traffic.cli import main
from chicken_traffic.errors import ChickenInputError
from chicken_traffic.experiment import collect_rows, simulate, summarise
from chicken_traffic.fit import read_observations
from chicken_traffic.solver import Y

from interrupt import interrupt_when_stderr_shows

SMALL = {"subjects": 6, "crossings": 8, "seed": 1}


@pytest.fixture(scope="module")
def crossings():
    return list(simulate(SMALL))


def test_layout_decision_period_and_speeds(crossings):
    rows = collect_rows(crossings)
    for crossing in crossings:
        r = crossing.rows
        for subject in range(SMALL["subjects"]):
            mine = r["subject"] == subject
            assert 6.0 <= r["pedestrian_distance_m"][mine][0] <= 8.0
            assert r["vehicle_distance_m"][mine][0] == pytest.approx(crossing.vehicle_start_m[subject])
            assert np.allclose(np.diff(r["time_s"][mine]), 0.5)
            moved = -np.diff(r["vehicle_distance_m"][mine])
            expected = np.where(r["vehicle_action"][mine][:-1] == "SLOW", 0.05, 0.1)  # 0.2 m/s, halved by SLOW
            assert np.allclose(moved, expected)
            walked = -np.diff(r["pedestrian_distance_m"][mine])
            assert np.all(walked > 0) and np.all(walked <= 0.4 * 1.5 * 0.5 + 1e-12)
    assert set(rows["pedestrian_action"]) == {"SLOW", "FAST"}
    # only games draw a yield: outside them both go FAST
    assert np.all(rows["pedestrian_action"][~rows["interesting"]] == "FAST")
    assert np.all(rows["vehicle_action"][~rows["interesting"]] == "FAST")


def test_experimenter_starts_the_vehicle_closer_after_a_pedestrian_win_and_further_after_a_loss(crossings):
    for before, after in zip(crossings, crossings[1:]):
        step = np.where(before.pedestrian_won, -0.2, 0.2)
        assert np.allclose(after.vehicle_start_m, np.clip(before.vehicle_start_m + step, 1.0, 8.0))
    outcomes = np.stack([c.pedestrian_won for c in crossings])
    assert outcomes.any() and not outcomes.all()
    assert not np.any(np.stack([c.crashed for c in crossings]) & outcomes)


def test_same_seed_same_experiment_other_seed_another():
    first, again = (collect_rows(list(simulate(SMALL))) for _ in range(2))
    other = collect_rows(list(simulate({**SMALL, "seed": 2})))
    assert all(np.array_equal(first[k], again[k], equal_nan=first[k].dtype.kind == "f") for k in first)
    assert not np.array_equal(first["pedestrian_distance_m"][:50], other["pedestrian_distance_m"][:50])


def test_the_simulated_pedestrian_plays_its_own_penalty_and_the_vehicle_its_own():
    rows = collect_rows(list(simulate({**SMALL, "u_crash": 3.0, "vehicle_u_crash": 100.0})))
    from chicken_traffic.curves import diagonal_yield_prob

    games = rows["interesting"]
    n = rows["game_boxes"][games]
    assert np.allclose(rows["pedestrian_yield_prob"][games], diagonal_yield_prob(3.0, n))
    assert np.allclose(rows["vehicle_yield_prob"][games], diagonal_yield_prob(100.0, n))


def test_summary_reports_interesting_share_and_win_rate_next_to_the_paper(crossings):
    summary = summarise(crossings, SMALL)
    assert summary["complete"] and summary["crossings_played"] == SMALL["crossings"]
    assert 0 < summary["interesting_share"] < summary["interesting_share_unfiltered"] < 1
    assert 0 <= summary["pedestrian_win_rate"] <= 1 and 0 < summary["crossings_won_by_pedestrian"] < 1
    assert summary["paper"]["interesting_share"] == pytest.approx(0.099, abs=0.001)
    rows = collect_rows(crossings)
    assert summary["recorded_rows"] == len(rows["time_s"]) and summary["interesting_rows"] == rows["interesting"].sum()


@pytest.mark.parametrize("change, message", [
    ({"subjects": 0}, "subjects"), ({"u_crash": -3}, "u_crash"), ({"colour": 1}, "unknown experiment setting"),
    ({"pedestrian_start_m": (8, 6)}, "pedestrian_start_m"),
])
def test_bad_settings_are_named_before_anything_runs(change, message):
    with pytest.raises(ChickenInputError, match=message):
        simulate({**SMALL, **change})


def test_synth_command_writes_observations_the_fit_reads(tmp_path, capsys):
    out = tmp_path / "data.csv"
    assert main(["synth", "--u-crash", "3", "--subjects", "5", "--crossings", "6", "--seed", "0", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "interesting states" in printed and "paper 9.9%" in printed
    summary = json.loads(out.with_suffix(".summary.json").read_text())
    observations = read_observations(out)
    assert len(observations) == summary["recorded_rows"] and summary["complete"]
    assert out.read_text().splitlines()[0].startswith("subject,crossing,time_s,pedestrian_distance_m,vehicle_distance_m")
    assert main(["synth", "--subjects", "2", "--crossings", "2", "--out", str(tmp_path / "d.parquet")]) == 0
    assert len(read_observations(tmp_path / "d.parquet")) > 0


@pytest.mark.parametrize("args, message", [
    (["--out", "x.txt"], "must end in .csv or .parquet"),
    (["--subjects", "0", "--out", "x.csv"], "experiment setting 'subjects' must be an integer in [1, 100000], got 0"),
    (["--set", "speed_noise", "--out", "x.csv"], "KEY=VALUE"),
])
def test_synth_bad_arguments_exit_2_with_one_line(tmp_path, monkeypatch, capsys, args, message):
    monkeypatch.chdir(tmp_path)
    assert main(["synth", *args]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_ctrl_c_keeps_the_crossings_played_so_far(tmp_path):
    out = tmp_path / "long.csv"
    command = [sys.executable, "-m", "chicken_traffic.cli", "synth", "--subjects", "5", "--crossings", "100000", "--out", str(out)]
    returncode, err = interrupt_when_stderr_shows(command, b"crossings:", settle_s=0.5)  # the progress bar: the loop runs
    assert returncode == 130, err.decode()
    summary = json.loads(out.with_suffix(".summary.json").read_text())
    assert summary["complete"] is False and summary["crossings_played"] > 0
    assert len(read_observations(out)) > 0 and b"incomplete" in err


def test_crossings_cut_by_the_time_limit_are_neither_won_nor_crashed():
    cut = list(simulate({**SMALL, "max_time_s": 5.0}))  # nobody reaches the conflict point in 5 s
    assert not np.any([c.pedestrian_won | c.crashed for c in cut])
    assert max(collect_rows(cut)["time_s"]) < 5.0


def test_the_envelope_as_dead_mans_handle_aborts_crossings_and_no_crash_is_left():
    pure = list(simulate({**SMALL, "crossings": 20}))
    safe = list(simulate({**SMALL, "crossings": 20, "safety": "envelope"}))
    assert np.stack([c.crashed for c in pure]).any()  # the pure model meets within the pass time
    assert not np.stack([c.crashed for c in safe]).any()  # with the handle nobody does
    aborted = np.stack([c.aborted for c in safe])
    assert aborted.any() and not np.stack([c.aborted for c in pure]).any()
    # an aborted crossing is a pedestrian loss, and its rows end where the pod stopped
    assert not (aborted & np.stack([c.pedestrian_won for c in safe])).any()
    summary = summarise(safe, {**SMALL, "crossings": 20, "safety": "envelope"})
    assert summary["envelope_stops"] == aborted.sum()
    assert summary["envelope_stops_per_540_crossings"] == pytest.approx(aborted.mean() * 540)
    assert summary["paper"]["envelope_stops_per_540_crossings"] == 3


def test_the_pod_is_stopped_where_it_could_no_longer_stop_short_of_the_pedestrians_path():
    """The pod (0.2 m/s, braking 1 m/s^2 comfortably, 2 at most) from 4.3 m, people from 8.6 m at
    0.4 m/s: both due at once. Zone: the person's path +- its radius 0.24 m. The pod keeps the option
    while d - 0.24 - 0.2 (margin) - 0.2 * 0.5 (one period) >= 0.2^2 / (2 * 2), i.e. d >= 0.55 m (at SLOW,
    0.1 m/s: d >= 0.49 m), and can stop comfortably while d - 0.24 >= 0.2^2 / 2: it stops in between."""
    settings = {"subjects": 40, "crossings": 1, "seed": 0, "pedestrian_start_m": (8.6, 8.6), "speed_noise": 0.0,
                "acceleration_m": 0.0, "safety": "envelope"}
    (crossing,) = simulate(settings)
    rows = crossing.rows
    stopped = np.flatnonzero(crossing.aborted)
    assert len(stopped) > 10
    for subject in stopped:
        last = rows["vehicle_distance_m"][rows["subject"] == subject][-1]  # its last decision: the stop
        assert 0.26 <= last < 0.55, (subject, last)
    assert not (crossing.pedestrian_won | crossing.crashed)[stopped].any()


def test_subjects_drawn_from_a_lognormal_each_play_their_own_penalty(tmp_path, capsys):
    """``synth --u-crash 10 --u-crash-sigma 0.7``: each subject one draw, its games that penalty's."""
    out = tmp_path / "population.csv"
    assert main(["synth", "--u-crash", "10", "--u-crash-sigma", "0.7", "--subjects", "400", "--crossings", "2", "--seed", "2",
                 "--out", str(out)]) == 0
    assert len(read_observations(out)) > 0  # the fit reads it, the extra column too
    with open(out, newline="") as handle:
        rows = list(csv.DictReader(handle))
    own = {}
    for row in rows:
        own.setdefault(row["subject"], set()).add(row["pedestrian_u_crash"])
    assert all(len(values) == 1 for values in own.values())  # drawn once per subject
    logs = np.log([float(next(iter(v))) for v in own.values()])
    # 400 subjects: standard errors 0.035 (median of the log) and 0.025 (its sd)
    assert np.median(logs) == pytest.approx(np.log(10.0), abs=0.12)
    assert np.std(logs) == pytest.approx(0.7, abs=0.08)
    games = [r for r in rows if r["interesting"] == "true"]
    assert len(games) > 20
    # each subject's largest game first: the solver's cache answers the smaller ones (0.4 s, not 5 s, for ~4,400 games)
    for row in sorted(games, key=lambda r: (r["pedestrian_u_crash"], -int(r["game_boxes"]))):
        n, u = int(row["game_boxes"]), float(row["pedestrian_u_crash"])
        assert float(row["pedestrian_yield_prob"]) == pytest.approx(solve(u, n + 1).yield_prob[n, n, Y], rel=1e-4, abs=1e-6)


def test_the_progress_bar_counts_every_subjects_crossings(tmp_path, capsys):
    """27 subjects x 2 crossings are 54 crossings played, not 2 (the bar's total was --crossings)."""
    assert main(["synth", "--subjects", "27", "--crossings", "2", "--out", str(tmp_path / "d.csv")]) == 0
    bar = capsys.readouterr().err.replace("\r", "\n")
    assert re.search(r"crossings: +0%\|.*\| 0/54 ", bar) and "/2 " not in bar


def test_set_numbers_beyond_their_range_are_named_with_it(tmp_path, capsys):
    digits = "1" + "0" * 400  # a JSON integer no float holds
    assert main(["synth", "--set", f"max_time_s={digits}", "--out", str(tmp_path / "d.csv")]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and re.search(r"experiment setting 'max_time_s' must be a number in \(0, 1e\+07\] s, got 1000", err)
