"""The command-line options no other test exercised (issue 15), each shown to change the result as it
should, against a value worked out independently, with its bad value refused in one line (exit 2).

Independent values: the (2, 2) closed form of docs/model.md, ``p = (c - t/2) / (2c - t/2)`` for penalty
``c`` and tick cost ``t``; the rule of docs/model.md's "Unequal penalties" that each player yields as
in the symmetric game with the *other's* penalty (read off :func:`chicken_traffic.solve` of that
symmetric game); box counts and speeds done by hand. Commands run in-process through
:func:`chicken_traffic.cli.main`, except ros-bridge, whose logging and DDS participant belong to
its process.

Not covered here: ``simulate --gui`` (sumo-gui needs a display). Options other test files already
exercise with their effect are left to them (``solve --size/--json/--out``, ``fit --state/--population/
--no-plots``, ``synth --u-crash-sigma``, ``simulate --policy/--pedestrians/--seed/--overwrite/
--no-decisions``, ``compare`` and ``sweep``'s execution options, ``ros-bridge --config/--set/--record/
--domain-id``, ``replay --json/--out``).
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from chicken_traffic import ChickenController, solve
from chicken_traffic.cli import main
from chicken_traffic.curves import diagonal_yield_prob
from pod_recordings import record_pod_run

ROOT = Path(__file__).resolve().parents[1]


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def one_error_line(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    """The one stderr line of a refused command (exit code 2, nothing else on stderr, no traceback)."""
    try:
        code = main(list(argv))
    except SystemExit as exit_:  # argparse's own checks exit from inside parse_args
        code = exit_.code
    err = capsys.readouterr().err
    assert code == 2 and len(err.splitlines()) == 1 and "Traceback" not in err, err
    return err.strip()


def closed_form_2_2(c: float, t: float = 1.0) -> float:
    """P(SLOW) at (2, 2) for penalty c and tick cost t (docs/model.md, 'The last decision'); 0 below c = t/2."""
    return (c - t / 2) / (2 * c - t / 2) if c > t / 2 else 0.0


def symmetric_diagonal(u_crash: float, size: int) -> np.ndarray:
    """P(SLOW) of either player at each diagonal state (n, n) of the symmetric game."""
    table = solve(u_crash, size=size).yield_prob
    return np.array([table[n, n, 0] for n in range(size)])


# --- solve --u-time ----------------------------------------------------------------------------------


@pytest.mark.parametrize("u_time, expected", [("1", 5 / 11), ("4", 1 / 4), ("8", 0.0)])
def test_solve_u_time_is_the_cost_of_a_tick(capsys, u_time, expected):
    """Penalty 3 at (2, 2): t = 1 gives 2.5/5.5, t = 4 gives 1/4, t = 8 (> 2c) nobody yields."""
    code, out, _ = run(capsys, "solve", "--u-crash", "3", "--u-time", u_time, "--size", "3", "--json")
    report = json.loads(out)
    assert code == 0 and report["u_time"] == float(u_time)
    assert report["diagonal"][0]["yield_prob_y"] == pytest.approx(expected, abs=1e-12)


def test_solve_u_time_scales_the_game_only_the_values_change(capsys):
    """Doubling every cost (penalty 6, tick 2) leaves the equilibria of penalty 3, tick 1, and doubles
    the values."""
    _, out, _ = run(capsys, "solve", "--u-crash", "6", "--u-time", "2", "--size", "12", "--json")
    _, base, _ = run(capsys, "solve", "--u-crash", "3", "--size", "12", "--json")
    scaled, plain = json.loads(out)["diagonal"], json.loads(base)["diagonal"]
    assert [r["yield_prob_y"] for r in scaled] == pytest.approx([r["yield_prob_y"] for r in plain], abs=1e-12)
    assert [r["value_y"] for r in scaled] == pytest.approx([2 * r["value_y"] for r in plain], rel=1e-12)


# --- curve --vehicle-u-crash, --max-distance, --pedestrian-box ----------------------------------------


def curve_rows(capsys, out: Path, *options: str) -> list[dict[str, str]]:
    assert main(["curve", *options, "--out", str(out)]) == 0
    capsys.readouterr()
    with (out / "model_curves.csv").open() as handle:
        return list(csv.DictReader(handle))


def test_curve_vehicle_u_crash_sets_the_pedestrians_yield_probability(capsys, tmp_path):
    """Against a 100 s vehicle a 3 s pedestrian yields as a symmetric 100 s player, whatever its own
    penalty: at (2, 2) 99.5/199.5 (a 3 s vehicle would give 2.5/5.5, tests/test_cli.py), at 4 and 3 boxes
    as solve(100) says, and the 3 s and 100 s pedestrians' curves are one. Fig. 8's line is the product
    of the earlier FAST choices, done here by hand."""
    rows = curve_rows(capsys, tmp_path, "--u-crash", "3", "100", "--vehicle-u-crash", "100", "--max-distance", "0.8")
    three = [r for r in rows if r["u_crash"] == "3"]
    assert [int(r["boxes"]) for r in three] == [4, 3, 2]
    p = [float(r["yield_prob"]) for r in three]
    hundred = symmetric_diagonal(100.0, 5)
    assert p == pytest.approx([hundred[4], hundred[3], closed_form_2_2(100.0)], abs=1e-6)
    assert p == [float(r["yield_prob"]) for r in rows if r["u_crash"] == "100"]
    reach = [float(r["reach_without_yield"]) for r in three]
    assert reach == pytest.approx([1.0, 1 - p[0], (1 - p[0]) * (1 - p[1])], abs=2e-6)


def test_curve_vehicle_u_crash_out_of_range_names_the_option(capsys, tmp_path):
    err = one_error_line(capsys, "curve", "--u-crash", "3", "--vehicle-u-crash", "0", "--out", str(tmp_path / "c"))
    assert err == "chicken-traffic curve: error: --vehicle-u-crash must be a number in (0, 1e+300] s, got 0.0"
    assert "invalid float value: 'x'" in one_error_line(capsys, "curve", "--vehicle-u-crash", "x")
    assert not (tmp_path / "c").exists()


def test_curve_max_distance_and_pedestrian_box_set_the_states_drawn(capsys, tmp_path):
    """Boxes of 0.5 m out to 1.7 m: floor(3.4) = 3 boxes, so states 3 and 2 at 1.5 and 1.0 m, with the
    yield probabilities of those states (the state is the box count, whatever a box measures)."""
    rows = curve_rows(capsys, tmp_path, "--u-crash", "10", "--pedestrian-box", "0.5", "--max-distance", "1.7")
    assert [int(r["boxes"]) for r in rows] == [3, 2]
    assert [float(r["distance_m"]) for r in rows] == pytest.approx([1.5, 1.0])
    assert [float(r["yield_prob"]) for r in rows] == pytest.approx([symmetric_diagonal(10.0, 4)[3], closed_form_2_2(10.0)], abs=1e-6)


# --- decide --pedestrian-u-crash, --u-crash, --seed ---------------------------------------------------

# A game at (2, 2): the vehicle 0.2 m from the conflict point (2 boxes of 0.08 m, 1 s at 0.2 m/s), the
# pedestrian 0.5 m (2 boxes of 0.2 m, 1.25 s at 0.4 m/s): 0.25 s apart, inside the 0.5 s pass time.
AT_2_2 = ["--vehicle", "0,0", "--path", "0,0", "10,0", "--pedestrian", "0.2,-0.5", "--velocity", "0,0.4"]


def decide(capsys, *options: str) -> dict:
    code, out, _ = run(capsys, "decide", *AT_2_2, *options)
    assert code == 0
    return json.loads(out)


@pytest.mark.parametrize("options, vehicle_c, pedestrian_c", [
    ([], 100.0, 100.0),
    (["--pedestrian-u-crash", "3"], 100.0, 3.0),
    (["--u-crash", "10", "--pedestrian-u-crash", "3"], 10.0, 3.0),
    (["--u-crash", "10"], 10.0, 10.0),  # the pedestrian's defaults to the vehicle's
])
def test_decide_penalties_each_set_the_other_players_yield_probability(capsys, options, vehicle_c, pedestrian_c):
    """Each player's P(SLOW) at (2, 2) is the closed form at the *other's* penalty."""
    decision = decide(capsys, *options)
    assert (decision["game_boxes"], decision["reason"]) == (2, "game")
    assert decision["vehicle_yield_prob"] == pytest.approx(closed_form_2_2(pedestrian_c), abs=1e-12)
    assert decision["pedestrian_yield_prob"] == pytest.approx(closed_form_2_2(vehicle_c), abs=1e-12)


def test_decide_seed_draws_reproducibly_and_another_seed_may_draw_otherwise(capsys):
    """The vehicle yields with p = 99.5/199.5 here: over seeds 0..19 both actions come up; each seed
    draws what the controller's public API draws with it, every time; no --seed is seed 0."""
    actions = {}
    for seed in range(20):
        decision = decide(capsys, "--seed", str(seed))
        assert decide(capsys, "--seed", str(seed)) == decision
        api = ChickenController(u_crash=100.0, seed=seed).decide((0, 0), [(0, 0), (10, 0)], (0.2, -0.5), (0, 0.4))
        assert decision["action"] == api.action
        actions[seed] = decision["action"]
    assert set(actions.values()) == {"FAST", "SLOW"}
    assert decide(capsys)["action"] == actions[0]


@pytest.mark.parametrize("options, message", [
    (["--pedestrian-u-crash", "0"], "controller setting 'pedestrian_u_crash' must be a number in (0, 1e+300] s or None, got 0.0"),
    (["--seed", "-1"], "controller setting 'seed' must be an integer >= 0 or None, got -1"),
])
def test_decide_bad_penalty_and_seed_are_one_line(capsys, options, message):
    assert one_error_line(capsys, "decide", *AT_2_2, *options) == f"chicken-traffic decide: error: {message}"
    assert "invalid int value: '1.5'" in one_error_line(capsys, "decide", *AT_2_2, "--seed", "1.5")


# --- fit --u-bounds, --pedestrian-box, --vehicle-box, --slow-below, --skip-first-m ----------------------

HEADER = "subject,crossing,time_s,pedestrian_boxes,pedestrian_action,interesting\n"


def fit(capsys, data: Path, out: Path, *options: str) -> tuple[dict, list[dict[str, str]], str]:
    """report.json, yield_by_distance.csv and stdout of a fit without plots."""
    code, printed, err = run(capsys, "fit", str(data), "--out", str(out), "--no-plots", *options)
    assert code == 0, err
    with (out / "yield_by_distance.csv").open() as handle:
        table = list(csv.DictReader(handle))
    return json.loads((out / "report.json").read_text()), table, printed


@pytest.fixture(scope="module")
def three_second_file(tmp_path_factory) -> Path:
    """2000 actions drawn at 3 s over boxes 2..25, one crossing each (no filter removes any)."""
    rng = np.random.default_rng(11)
    boxes = rng.integers(2, 26, size=2000)
    slow = rng.random(2000) < diagonal_yield_prob(3.0, boxes)
    path = tmp_path_factory.mktemp("fit") / "three.csv"
    path.write_text(HEADER + "".join(f"s,{i},0,{b},{'SLOW' if s else 'FAST'},true\n" for i, (b, s) in enumerate(zip(boxes, slow))))
    return path


def test_fit_u_bounds_sets_the_search_range(capsys, tmp_path, three_second_file):
    """The default range holds the 3 s interval (about [2.5, 3.5] s, tests/test_fit_filters.py); an upper
    bound of 3.2 s cuts it: the upper end is open, the status lower-bound, and the profile spans
    exactly 0.6 .. 3.2 s."""
    report, _, _ = fit(capsys, three_second_file, tmp_path / "a", "--skip-first-m", "0")
    assert report["status"] == "fitted" and report["u_crash_ci95"][0] < 3.0 < 3.2 < report["u_crash_ci95"][1]
    report, _, printed = fit(capsys, three_second_file, tmp_path / "b", "--skip-first-m", "0", "--u-bounds", "0.6", "3.2")
    assert report["search_bounds"] == [0.6, 3.2] and report["status"] == "lower-bound"
    assert report["u_crash_ci95"][0] < 3.0 and report["u_crash_ci95"][1] is None and report["ci95_open"] == [False, True]
    assert printed.startswith("lower-bound: U_crash = ") and ", open]" in printed.splitlines()[0]
    with (tmp_path / "b" / "profile_likelihood.csv").open() as handle:
        profile = [float(r["u_crash"]) for r in csv.DictReader(handle)]
    assert profile[0] == pytest.approx(0.6) and profile[-1] == pytest.approx(3.2) and len(profile) == 141


def test_fit_u_bounds_reversed_is_one_line(capsys, tmp_path, three_second_file):
    err = one_error_line(capsys, "fit", str(three_second_file), "--out", str(tmp_path / "o"), "--u-bounds", "3", "2")
    assert err == ("chicken-traffic fit: error: fit setting 'u_bounds' must be a pair [low, high] of numbers in (0.5, 1e+300] s "
                   "with low < high, got (3.0, 2.0)")
    assert not (tmp_path / "o").exists()


def distances_file(path: Path, metres: list[float], vehicle_m: list[float] | None = None) -> Path:
    """One row per crossing at these pedestrian (and vehicle) distances, all FAST and interesting."""
    vehicle = vehicle_m or [""] * len(metres)
    path.write_text("subject,crossing,time_s,pedestrian_distance_m,vehicle_distance_m,pedestrian_action,interesting\n"
                    + "".join(f"s,{i},0,{d},{v},FAST,true\n" for i, (d, v) in enumerate(zip(metres, vehicle))))
    return path


def test_fit_pedestrian_box_sets_the_box_counts_and_distances(capsys, tmp_path):
    """2.0, 1.0 and 0.9 m: 10, 5 and 4 boxes of 0.2 m, all fitted; of 0.5 m, 4, 2 and 1 boxes, the last a
    crash cell (no prediction), and the table's distances are the boxes times 0.5 m."""
    data = distances_file(tmp_path / "d.csv", [2.0, 1.0, 0.9])
    report, table, _ = fit(capsys, data, tmp_path / "a", "--skip-first-m", "0")
    assert report["filter_counts"]["kept"] == 3 and sorted(int(r["boxes"]) for r in table) == [4, 5, 10]
    report, table, _ = fit(capsys, data, tmp_path / "b", "--skip-first-m", "0", "--pedestrian-box", "0.5")
    assert report["filter_counts"]["no_prediction"] == 1 and report["filter_counts"]["kept"] == 2 and report["pedestrian_box"] == 0.5
    assert [(int(r["boxes"]), float(r["distance_m"])) for r in table] == [(4, 2.0), (2, 1.0)]


def test_fit_vehicle_box_sets_the_game_state(capsys, tmp_path):
    """Pedestrian 2.0 m (10 boxes), vehicle 0.4 m: 5 boxes of 0.08 m, 2 of 0.2 m; the game is played at
    the smaller count (at least 2), so --state game fits at 5, and at 2 with --vehicle-box 0.2."""
    data = distances_file(tmp_path / "d.csv", [2.0], vehicle_m=[0.4])
    _, table, _ = fit(capsys, data, tmp_path / "a", "--skip-first-m", "0", "--state", "game")
    assert [int(r["boxes"]) for r in table] == [5]
    _, table, _ = fit(capsys, data, tmp_path / "b", "--skip-first-m", "0", "--state", "game", "--vehicle-box", "0.2")
    assert [int(r["boxes"]) for r in table] == [2]


def test_fit_slow_below_sets_the_speed_under_which_an_action_reads_slow(capsys, tmp_path):
    """No action column: 2.0, 1.875, 1.75, 1.625 m at 0.5 s steps is 0.25 m/s throughout (exact in binary).
    Under the default threshold (0.3 m/s) the three inferable rows are SLOW; under 0.2 they are FAST;
    0.25 itself is not below 0.25 (strict), so FAST too. The last row has no motion after it."""
    data = tmp_path / "raw.csv"
    data.write_text("subject,crossing,time_s,pedestrian_distance_m,interesting\n"
                    + "".join(f"s,1,{0.5 * i},{2.0 - 0.125 * i},true\n" for i in range(4)))
    for threshold, slow in ((None, 3), ("0.2", 0), ("0.25", 0), ("0.26", 3)):
        options = ["--skip-first-m", "0", *(["--slow-below", threshold] if threshold else [])]
        report, table, _ = fit(capsys, data, tmp_path / f"o{threshold}", *options)
        assert sum(int(r["slow"]) for r in table) == slow and report["n_observations"] == 3


def test_fit_skip_first_m_sets_the_distance_dropped_at_the_start(capsys, tmp_path):
    """One crossing at 5.0, 4.2, 4.0, 3.0 and 2.6 m: the default 2 m drops the first three (3.0 m is 2 m
    on and stays), --skip-first-m 1 only the first two."""
    data = tmp_path / "d.csv"
    data.write_text("subject,crossing,time_s,pedestrian_distance_m,pedestrian_action,interesting\n"
                    + "".join(f"s,1,{0.5 * i},{d},FAST,true\n" for i, d in enumerate([5.0, 4.2, 4.0, 3.0, 2.6])))
    report, _, _ = fit(capsys, data, tmp_path / "a")
    assert report["filter_counts"]["first_2m"] == 3 and report["n_observations"] == 2
    report, _, _ = fit(capsys, data, tmp_path / "b", "--skip-first-m", "1")
    assert report["filter_counts"]["first_2m"] == 2 and report["n_observations"] == 3


@pytest.mark.parametrize("options, message", [
    (["--pedestrian-box", "0"], "fit setting 'pedestrian_box' must be a number in [1e-06, 1e+07] m, got 0.0"),
    (["--vehicle-box", "-1"], "fit setting 'vehicle_box' must be a number in [1e-06, 1e+07] m, got -1.0"),
    (["--slow-below", "0"], "fit setting 'slow_below_m_s' must be a number in (0, 1000] m/s, got 0.0"),
    (["--skip-first-m", "-1"], "fit setting 'skip_first_m' must be a number in [0, 1e+07] m, got -1.0"),
])
def test_fit_bad_boxes_speed_and_skip_are_one_line_naming_the_setting(capsys, tmp_path, options, message):
    data = distances_file(tmp_path / "d.csv", [2.0, 1.0])
    assert one_error_line(capsys, "fit", str(data), "--out", str(tmp_path / "o"), *options) == f"chicken-traffic fit: error: {message}"


# --- synth --vehicle-u-crash, --seed, --safety ---------------------------------------------------------


def synth(capsys, out: Path, *options: str) -> tuple[list[dict[str, str]], dict]:
    code, _, err = run(capsys, "synth", "--subjects", "4", "--crossings", "3", *options, "--out", str(out))
    assert code == 0, err
    with out.open() as handle:
        return list(csv.DictReader(handle)), json.loads(out.with_suffix(".summary.json").read_text())


@pytest.mark.parametrize("vehicle, expected", [(["--vehicle-u-crash", "10"], 10.0), ([], 100.0)])
def test_synth_vehicle_u_crash_is_the_penalty_the_vehicle_yields_with(capsys, tmp_path, vehicle, expected):
    """Each player solves the symmetric game with its own penalty (docs/fit.md): at every game the
    vehicle's P(SLOW) is the symmetric game's at its penalty (10 s given, else 100 s), the pedestrians'
    at their 3 s, read off solve() at the state played."""
    rows, _ = synth(capsys, tmp_path / "d.csv", "--seed", "0", *vehicle)
    games = [r for r in rows if r["interesting"] == "true"]
    assert games
    size = max(int(r["game_boxes"]) for r in games) + 1
    vehicle_p, pedestrian_p = symmetric_diagonal(expected, size), symmetric_diagonal(3.0, size)
    for r in games:
        n = int(r["game_boxes"])
        assert float(r["vehicle_yield_prob"]) == pytest.approx(vehicle_p[n], rel=1e-5, abs=1e-12)
        assert float(r["pedestrian_yield_prob"]) == pytest.approx(pedestrian_p[n], rel=1e-5, abs=1e-12)


def test_synth_seed_reproduces_a_run_and_another_seed_plays_another(capsys, tmp_path):
    synth(capsys, tmp_path / "a.csv", "--seed", "5")
    synth(capsys, tmp_path / "b.csv", "--seed", "5")
    synth(capsys, tmp_path / "c.csv", "--seed", "6")
    assert (tmp_path / "a.csv").read_bytes() == (tmp_path / "b.csv").read_bytes()
    assert (tmp_path / "a.csv").read_bytes() != (tmp_path / "c.csv").read_bytes()


def test_synth_safety_envelope_turns_the_crashes_into_stops(capsys, tmp_path):
    """Seed 1, 4 x 3 crossings: the pure model crashes in some; beneath the envelope none crashes
    (docs/fit.md: 0 crashes), its stops are counted and scaled to 540 crossings by hand."""
    _, pure = synth(capsys, tmp_path / "pure.csv", "--seed", "1", "--set", "max_time_s=60")
    _, guarded = synth(capsys, tmp_path / "env.csv", "--seed", "1", "--set", "max_time_s=60", "--safety", "envelope")
    assert pure["crash_rate"] > 0 and pure["envelope_stops"] == 0
    assert guarded["crash_rate"] == 0 and guarded["envelope_stops"] > 0
    assert guarded["envelope_stops_per_540_crossings"] == pytest.approx(guarded["envelope_stops"] / 12 * 540)


@pytest.mark.parametrize("options, message", [
    (["--vehicle-u-crash", "0"], "chicken-traffic synth: error: experiment setting 'vehicle_u_crash' must be a number in (0, 1e+300] s, got 0.0"),
    (["--seed", "-1"], "chicken-traffic synth: error: experiment setting 'seed' must be an integer >= 0, got -1"),
    (["--safety", "brakes"], "chicken-traffic synth: error: argument --safety: invalid choice: 'brakes' (choose from 'envelope', 'none') "
                             "(see chicken-traffic synth --help)"),
])
def test_synth_bad_vehicle_penalty_seed_and_safety_are_one_line(capsys, tmp_path, options, message):
    assert one_error_line(capsys, "synth", *options, "--out", str(tmp_path / "x.csv")) == message
    assert not (tmp_path / "x.csv").exists()


# --- replay --seed ----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def recording(tmp_path_factory) -> Path:
    """3 s of the pod's inputs on a collision course, decided and recorded with seed 3 as the node does."""
    pytest.importorskip("mcap_ros2")
    return record_pod_run(tmp_path_factory.mktemp("replay") / "pod.mcap")


def replayed(capsys, recording: Path, seed: str, table: bool = False) -> tuple[int, dict, list[str] | None]:
    """Exit code, the JSON report and (with ``table``: --out's decisions.csv) the replayed actions."""
    out = recording.parent / f"out{seed}"
    code, printed, _ = run(capsys, "replay", str(recording), "--json", "--seed", seed, *(["--out", str(out)] if table else []))
    report = json.loads(printed[: printed.rindex("}") + 1])
    if not table:
        return code, report, None
    with (out / "decisions.csv").open() as handle:
        return code, report, [row["replayed_action"] for row in csv.DictReader(handle)]


def test_replay_seed_is_reproducible_and_another_seed_draws_other_actions(capsys, recording):
    """The recorded seed (3) given replays every decision identically (exit 0); seed 11 draws other
    actions than seed 3 and seed 12, and the same ones again, while the games (every field but the
    draw) stay those recorded; a seed other than the recorded one is no disagreement (exit 0)."""
    code, report, _ = replayed(capsys, recording, "3")
    assert code == 0 and (report["seed"], report["recorded_seed"]) == (3, 3) and report["identical"] == report["decisions"] == 30
    code, report, eleven = replayed(capsys, recording, "11", table=True)
    assert code == 0 and report["seed"] == 11 and report["same_game"] == report["decisions"] == 30 and report["identical"] < 30
    assert replayed(capsys, recording, "11")[1] == report
    assert replayed(capsys, recording, "12", table=True)[2] != eleven


def test_replay_bad_seed_is_one_line_naming_the_option(capsys, recording):
    """Before: '-1' reached the replay's core and read as 'pod.mcap is not a readable chicken-traffic
    recording: ChickenInputError: ...', blaming the file."""
    assert one_error_line(capsys, "replay", str(recording), "--seed", "-1") == "chicken-traffic replay: error: --seed must be an integer >= 0, got -1"
    assert "invalid int value: 'x'" in one_error_line(capsys, "replay", str(recording), "--seed", "x")


# --- ros-bridge --u-crash, --seed, --quiet, --backend cyclonedds ---------------------------------------


def test_ros_bridge_u_crash_seed_and_quiet_reach_the_node(tmp_path):
    """Two short node processes on their own loopback DDS domains, explicitly on Cyclone DDS: the one
    given --u-crash 3 --seed 5 --quiet records a controller with 3 s and seed 5 and logs no INFO line;
    the other records the defaults (100 s, a drawn seed) and logs its start at INFO."""
    pytest.importorskip("cyclonedds")
    from test_ros_node import DOMAINS
    from vehicle_io.recording import Recording, read_recording
    from vehicle_io.transport_cyclone import loopback_config

    env = {**os.environ, "CYCLONEDDS_URI": loopback_config()}
    runs = {"given": ["--u-crash", "3", "--seed", "5", "--quiet"], "default": []}
    processes = {name: subprocess.Popen([sys.executable, "-m", "chicken_traffic.cli", "ros-bridge", "--backend", "cyclonedds",
                                         "--domain-id", str(next(DOMAINS)), "--duration", "0.5", "--record", str(tmp_path / f"{name}.mcap"),
                                         *options], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                 for name, options in runs.items()}
    errs = {}
    for name, process in processes.items():
        try:
            _, errs[name] = process.communicate(timeout=60)
        finally:
            process.kill()
        assert process.returncode == 0, errs[name]
    configs = {}
    for name in runs:
        found = Recording()
        list(read_recording(tmp_path / f"{name}.mcap", found))
        configs[name] = found.config["controller"]
    assert (configs["given"]["u_crash"], configs["given"]["seed"]) == (3.0, 5)
    assert configs["default"]["u_crash"] == 100.0 and isinstance(configs["default"]["seed"], int)
    assert "INFO" not in errs["given"] and "ros-bridge: INFO cyclonedds on domain" in errs["default"]


@pytest.mark.parametrize("options, message", [
    (["--u-crash", "0"], "controller setting 'u_crash' must be a number in (0, 1e+300] s, got 0.0"),
    (["--seed", "-1"], "controller setting 'seed' must be an integer >= 0 or None, got -1"),
])
def test_ros_bridge_bad_penalty_and_seed_are_one_line_before_any_participant(capsys, options, message):
    assert one_error_line(capsys, "ros-bridge", "--duration", "1", *options) == f"chicken-traffic ros-bridge: error: {message}"


# --- compare --decisions ----------------------------------------------------------------------------


def test_compare_decisions_writes_each_runs_decisions(capsys, tmp_path):
    """Without --decisions a study writes none (tests/test_sumo_cli.py); with it, every run has its
    per-step decisions.csv (gzipped, as a study's outputs are)."""
    pytest.importorskip("libsumo")
    code, _, err = run(capsys, "compare", str(ROOT / "scenarios/crosswalk.toml"), "--policies", "chicken", "--duration", "2",
                       "--jobs", "1", "--decisions", "--out", str(tmp_path), "--quiet")
    assert code == 0, err
    runs = sorted(tmp_path.glob("runs/*/summary.json"))
    assert len(runs) == 1 and list(runs[0].parent.glob("decisions.csv*"))
