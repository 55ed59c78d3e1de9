"""The fit's filters and its no-signal rule, at the cases the older tests leave open (issue 15).

Every expected value below is worked out by hand from the documented rules (docs/fit.md,
``filter_observations``' docstring): rows are given as box counts or metres chosen so that each
rule and its mutated twin (keep the last row instead of the first, measure from the farthest
instead of the first observation, ``<`` against ``<=``, ``and`` against ``or``) keep different rows.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pytest

from chicken_traffic.curves import diagonal_yield_prob
from chicken_traffic.fit import (
    CHI2_1DOF_95,
    BoxCounts,
    FitResult,
    filter_observations,
    fit_report,
    fitted_state,
    fit_u_crash,
    log_likelihoods,
    observations_from_columns,
)

NO_SKIP = {"skip_first_m": 0.0}


def rows(subject: str, crossing: int, *, boxes: Sequence[float | str] | None = None, metres: Sequence[float | str] | None = None,
         actions: Sequence[str] | None = None, interesting: Sequence[bool] | None = None, start: float = 0.0) -> dict[str, list]:
    """One crossing's rows, 0.5 s apart from ``start``; box counts or metres; FAST and interesting by default."""
    values = list(boxes if boxes is not None else metres)
    count = len(values)
    columns = {"subject": [subject] * count, "crossing": [crossing] * count, "time_s": [start + 0.5 * i for i in range(count)],
               "pedestrian_action": list(actions or ["FAST"] * count), "interesting": list(interesting or [True] * count)}
    columns["pedestrian_boxes" if boxes is not None else "pedestrian_distance_m"] = values
    return columns


def joined(*parts: dict[str, list]) -> dict[str, list]:
    return {key: [v for part in parts for v in part[key]] for key in parts[0]}


def kept_rows(columns: dict[str, list], config: dict | None = None) -> tuple[list[tuple[str, float]], dict[str, int]]:
    """(subject, time) of each kept row, and the filter counts."""
    kept, counts = filter_observations(observations_from_columns(columns, config), config)
    return list(zip(kept.subject.tolist(), kept.time_s.tolist())), counts


# --- the final box: its first row is kept, not its last ------------------------------------------


def test_the_final_box_keeps_its_first_row_and_drops_the_later_ones():
    """Boxes 5, 4, 3, 3, 3 with the actions F F F S S: the first row in box 3 (t = 1.0 s, FAST) stays,
    the two waiting rows after it (SLOW) go. Keeping the last would keep t = 2.0 s, a SLOW."""
    columns = rows("a", 1, boxes=[5, 4, 3, 3, 3], actions=["FAST", "FAST", "FAST", "SLOW", "SLOW"])
    kept, counts = filter_observations(observations_from_columns(columns, NO_SKIP), NO_SKIP)
    assert kept.time_s.tolist() == [0.0, 0.5, 1.0]
    assert kept.slow.tolist() == [False, False, False]
    assert counts["final_box_repeats"] == 2 and counts["kept"] == 3


def test_the_final_box_is_the_nearest_one_even_when_it_is_left_and_reached_again():
    """Boxes 5, 3, 4, 3, 2, 2 hold the final box 2 twice: its first (t = 2.0) stays, t = 2.5 goes; the
    two rows in box 3 are not in the final box and both stay."""
    kept, counts = kept_rows(rows("a", 1, boxes=[5, 3, 4, 3, 2, 2]), NO_SKIP)
    assert [t for _, t in kept] == [0.0, 0.5, 1.0, 1.5, 2.0]
    assert counts["final_box_repeats"] == 1


def test_the_final_box_is_each_crossings_own_and_unknown_distances_are_not_a_box():
    """Crossing a: boxes 6, 4, 3, (unknown), 3, 3 -> final box 3 (an unknown distance, box -1, is no
    box): t = 1.0 stays, t = 2.0 and 2.5 go. Crossing b: boxes 4, 3, 3, 2, 2 -> final box 2, so its
    two box-3 rows stay and only t = 2.0 goes. One minimum over both crossings (2) would keep all
    of a's box-3 rows; the unknown row as the minimum (-1) would keep them too."""
    columns = joined(rows("a", 1, boxes=[6, 4, 3, "", 3, 3]), rows("b", 1, boxes=[4, 3, 3, 2, 2]))
    kept, counts = kept_rows(columns, NO_SKIP)
    assert counts["final_box_repeats"] == 3
    assert kept == [("a", 0.0), ("a", 0.5), ("a", 1.0), ("b", 0.0), ("b", 0.5), ("b", 1.0), ("b", 1.5)]
    assert counts["not_interesting"] == 1  # a's unknown row: kept by the box filters, not interesting


# --- the first 2 m: from the first observation ------------------------------------------------------


def test_the_first_two_metres_are_measured_from_the_first_observation_not_the_farthest():
    """5.0 m, then back out to 5.6 and 6.0 m, then in: from the first (5.0 m) every row above 3.0 m is
    dropped (six rows) and 3.0 m itself, exactly 2 m on, stays. From the farthest (6.0 m) only the
    rows above 4.0 m would go (five) and 3.6 m would stay."""
    columns = rows("a", 1, metres=[5.0, 5.6, 6.0, 5.2, 4.4, 3.6, 3.0, 2.8, 2.4])
    kept, counts = filter_observations(observations_from_columns(columns))
    assert counts["first_2m"] == 6
    assert kept.pedestrian_distance_m.tolist() == [3.0, 2.8, 2.4]


def test_the_first_observation_is_the_earliest_in_time_not_the_first_in_the_file():
    """The same track, its rows given in reverse order: sorted by time, the start is still 5.0 m (t = 0),
    not 2.4 m (the file's first row, from which nothing would be 2 m away)."""
    columns = rows("a", 1, metres=[5.0, 5.6, 6.0, 5.2, 4.4, 3.6, 3.0, 2.8, 2.4])
    reversed_columns = {key: values[::-1] for key, values in columns.items()}
    kept, counts = filter_observations(observations_from_columns(reversed_columns))
    assert counts["first_2m"] == 6 and kept.pedestrian_distance_m.tolist() == [3.0, 2.8, 2.4]


def test_exactly_two_metres_from_the_start_is_kept_and_just_under_is_dropped():
    """Start 5.0 m: 3.01 m is 1.99 m on (dropped), 3.0 m exactly 2 m (kept). Start 5.6 m: 3.6 m is 2 m
    on in decimal, 1.9999999999999996 in floating point, and is kept as 2 m (the 1e-9 tolerance)."""
    columns = joined(rows("a", 1, metres=[5.0, 3.01, 3.0]), rows("b", 1, metres=[5.6, 3.6, 3.5]))
    kept, counts = kept_rows(columns)
    assert 5.6 - 3.6 < 2.0  # the case the tolerance is for
    assert kept == [("a", 1.0), ("b", 0.5), ("b", 1.0)]
    assert counts["first_2m"] == 3


def test_the_start_is_the_first_known_distance():
    """A crossing whose first row has no distance starts at its first known one, 5.0 m: 5.0 and 3.4 m
    are within 2 m of it and go, 2.9 m stays. The unknown row is no distance to drop; it goes later, as
    a row without a game (no box). A NaN start would drop nothing."""
    kept, counts = kept_rows(rows("a", 1, metres=["", 5.0, 3.4, 2.9, 2.5]))
    assert counts["first_2m"] == 2 and counts["not_interesting"] == 1
    assert kept == [("a", 1.5), ("a", 2.0)]


def test_skip_first_m_sets_the_distance_dropped():
    """--skip-first-m 1: from 5.0 m, 4.2 m (0.8 m on) goes and 4.0 m (1 m on) stays."""
    kept, counts = kept_rows(rows("a", 1, metres=[5.0, 4.2, 4.0, 3.0]), {"skip_first_m": 1.0})
    assert counts["first_2m"] == 2 and [t for _, t in kept] == [1.0, 1.5]


def test_a_row_at_the_tolerances_edge_counts_as_skip_first_m_on_and_stays():
    """The rule drops rows less than ``skip_first_m - 1e-9`` from the start. With 1.000000001 m that edge
    is 1.0 exactly in floating point: 4.0 m, 1.0 m on from 5.0 m, stays; 4.2 m (0.8 m on) goes."""
    assert 1.000000001 - 1e-9 == 1.0
    kept, counts = kept_rows(rows("a", 1, metres=[5.0, 4.2, 4.0, 3.0]), {"skip_first_m": 1.000000001})
    assert counts["first_2m"] == 2 and [t for _, t in kept] == [1.0, 1.5]


# --- the later filters at their boundaries ----------------------------------------------------------


def test_box_two_is_fitted_and_boxes_one_and_zero_are_crash_cells():
    """States n < 2 have no prediction (docs/fit.md: boxes 0-1); n = 2 is the first fitted state.
    Each box in its own crossing, so the final-box filter keeps them all."""
    columns = joined(*(rows("a", n, boxes=[n]) for n in (3, 2, 1, 0)))
    kept, counts = filter_observations(observations_from_columns(columns, NO_SKIP), NO_SKIP)
    assert sorted(kept.pedestrian_boxes.tolist()) == [2, 3]
    assert counts["no_prediction"] == 2


def test_uninteresting_rows_and_rows_without_an_action_are_counted_and_dropped():
    """Boxes 9, 8, 7, 6, 5: t = 0.5 had no game; t = 1.5's action is blank and inferred from the motion
    (one box, 0.2 m, in 0.5 s: 0.4 m/s, FAST); the last row's blank action has no following motion and
    stays unknown."""
    columns = rows("a", 1, boxes=[9, 8, 7, 6, 5], actions=["SLOW", "FAST", "FAST", "", ""],
                   interesting=[True, False, True, True, True])
    kept, counts = filter_observations(observations_from_columns(columns, NO_SKIP), NO_SKIP)
    assert counts == {"recorded": 5, "first_2m": 0, "final_box_repeats": 0, "not_interesting": 1, "no_prediction": 0,
                      "action_unknown": 1, "kept": 3}
    assert kept.time_s.tolist() == [0.0, 1.0, 1.5] and kept.slow.tolist() == [True, False, False]


def test_box_zero_is_a_final_box_like_any_other():
    """Boxes 3, 0, 0: the pedestrian ends at the conflict point, box 0 is the final box, its second row a
    repeat (1); the first row at 0 is then a crash cell (no prediction, 1). Leaving box 0 out of the
    final box would make box 3 final and count both 0s as crash cells."""
    _, counts = kept_rows(rows("a", 1, boxes=[3, 0, 0]), NO_SKIP)
    assert (counts["final_box_repeats"], counts["no_prediction"], counts["kept"]) == (1, 1, 1)


def test_a_crossing_without_a_known_distance_or_without_rows_passes_the_distance_filters():
    """Crossing a has no distance on any row: no start, nothing within 2 m of it, no final box; its rows
    go later, as rows without a game. No rows at all: every count is 0."""
    columns = joined(rows("a", 1, metres=["", ""]), rows("b", 1, metres=[5.0, 2.5]))
    kept, counts = kept_rows(columns)
    assert (counts["first_2m"], counts["final_box_repeats"], counts["not_interesting"]) == (1, 0, 2) and kept == [("b", 0.5)]
    observations = observations_from_columns(columns)
    none, counts = filter_observations(observations.take(np.zeros(len(observations), dtype=bool)))
    assert len(none) == 0 and set(counts.values()) == {0}


def test_the_game_state_is_the_smaller_box_count_at_least_two_and_a_recorded_one_as_is():
    """--state game: min(vehicle, pedestrian boxes), raised to 2; box 0 counts as a box (a player at the
    conflict point); an unknown count (-1) gives an unknown state (-1); a recorded game_boxes, 0
    included, is taken as it is. The default state is the pedestrian's box count."""
    columns = rows("a", 1, boxes=[1, 10, 0, 5, 6, 7])
    columns["vehicle_boxes"] = [5, 0, 5, "", 6, 3]
    columns["game_boxes"] = ["", "", "", "", 0, ""]
    observations = observations_from_columns(columns)
    assert fitted_state(observations, "game").tolist() == [2, 2, 2, -1, 0, 3]
    assert fitted_state(observations).tolist() == fitted_state(observations, "pedestrian").tolist() == [1, 10, 0, 5, 6, 7]


def test_the_filters_fit_the_state_the_setting_names():
    """Pedestrian at 1 box, vehicle at 5: the pedestrian's state (1) is a crash cell, the game's (2) is
    fitted; the pedestrian at 3 boxes, the vehicle at 1: state 3 against the game's 2."""
    columns = joined(rows("a", 1, boxes=[1]), rows("b", 1, boxes=[3]))
    columns["vehicle_boxes"] = [5, 1]
    _, counts = kept_rows(columns, {**NO_SKIP, "state": "game"})
    assert (counts["no_prediction"], counts["kept"]) == (0, 2)
    _, counts = kept_rows(columns, NO_SKIP)
    assert (counts["no_prediction"], counts["kept"]) == (1, 1)


# --- no signal: the likelihood-ratio threshold and both interval ends open ---------------------------


def result_with(likelihood_ratio: float, lower_open: bool, upper_open: bool) -> FitResult:
    """A FitResult whose only content is its likelihood ratio and open ends (the verdict reads nothing else)."""
    counts = BoxCounts.of(np.array([2, 3]), np.array([True, False]))
    return FitResult(u_crash_mle=5.0, ci95=(1.0, 20.0), lower_open=lower_open, upper_open=upper_open,
                     log_likelihood=likelihood_ratio / 2, constant_yield_prob=0.5, constant_log_likelihood=0.0,
                     candidates={}, counts=counts, bounds=(0.6, 1e6), profile_u=np.array([1.0]), profile_log_likelihood=np.array([0.0]))


@pytest.mark.parametrize("lower_open, upper_open, status", [
    (False, False, "fitted"), (True, False, "upper-bound"), (False, True, "lower-bound"), (True, True, "no-signal"),
])
def test_only_both_ends_open_together_read_no_signal(lower_open, upper_open, status):
    """With a large likelihood ratio the verdict follows the open ends alone: one open end is a bound
    (the interval says which side), both open is no signal (the interval spans the whole range)."""
    result = result_with(100.0, lower_open, upper_open)
    assert result.status == status and result.signal is (status != "no-signal")


def test_the_likelihood_ratio_threshold_is_inclusive():
    """2 dLL = 3.8414588... exactly (log_likelihood = CHI2 / 2, the constant 0: doubling is exact) is a
    signal (>=); the next float below is not."""
    assert result_with(CHI2_1DOF_95, False, False).likelihood_ratio == CHI2_1DOF_95
    assert result_with(CHI2_1DOF_95, False, False).status == "fitted"
    assert result_with(math.nextafter(CHI2_1DOF_95, 0.0), False, False).status == "no-signal"
    assert result_with(math.nextafter(CHI2_1DOF_95, 0.0), True, False).status == "no-signal"


@pytest.fixture(scope="module")
def three_second_data() -> tuple[np.ndarray, np.ndarray, float, float, float]:
    """2000 actions drawn at 3 s, with the profile-likelihood interval found by a second method: a
    fine grid (2001 points over 1..10 s) of the public log-likelihood, where it first falls 3.84/2
    below its maximum on each side."""
    rng = np.random.default_rng(11)
    boxes = rng.integers(2, 26, size=2000)
    slow = rng.random(2000) < diagonal_yield_prob(3.0, boxes)
    grid = np.exp(np.linspace(0.0, math.log(10.0), 2001))
    ll = log_likelihoods(grid, BoxCounts.of(boxes, slow))
    best = int(np.argmax(ll))
    below = ll < ll[best] - CHI2_1DOF_95 / 2
    low, high = grid[:best][below[:best]][-1], grid[best:][below[best:]][0]
    assert 2.0 < low < 3.0 < high < 4.0
    return boxes, slow, float(grid[best]), float(low), float(high)


def test_an_interval_end_just_inside_the_search_range_is_closed_and_just_outside_is_open(three_second_data):
    """A search bound 3% beyond the interval's end leaves that end closed, at the end found by the
    grid; 3% short of it, the likelihood never falls far enough inside the range and the end is open."""
    boxes, slow, best, low, high = three_second_data
    closed = fit_u_crash(boxes, slow, {"u_bounds": (low * 0.97, high * 1.03)})
    assert closed.status == "fitted" and not (closed.lower_open or closed.upper_open)
    assert closed.ci95 == pytest.approx((low, high), rel=2e-3) and closed.u_crash_mle == pytest.approx(best, rel=2e-3)
    upper = fit_u_crash(boxes, slow, {"u_bounds": (0.6, high * 0.97)})
    assert upper.status == "lower-bound" and upper.upper_open and not upper.lower_open
    assert upper.ci95 == pytest.approx((low, high * 0.97), rel=2e-3)
    lower = fit_u_crash(boxes, slow, {"u_bounds": (low * 1.03, 1e6)})
    assert lower.status == "upper-bound" and lower.lower_open and not lower.upper_open
    report = fit_report(lower)
    assert report["u_crash_ci95"][0] is None and report["u_crash_ci95"][1] == pytest.approx(high, rel=2e-3)
    assert report["u_crash_best"] == pytest.approx(best, rel=2e-3)


def test_both_ends_open_is_no_signal_however_large_the_likelihood_ratio(three_second_data):
    """Bounds inside the interval on both sides: the 3 s model beats a constant yield probability by
    far (2 dLL over 400, the constant computed here by hand), yet the range holds no end of the
    interval, and the report says no signal."""
    boxes, slow, _, low, high = three_second_data
    result = fit_u_crash(boxes, slow, {"u_bounds": (low * 1.03, high * 0.97)})
    p = slow.mean()
    constant = slow.sum() * math.log(p) + (~slow).sum() * math.log(1 - p)
    assert result.constant_log_likelihood == pytest.approx(constant, rel=1e-12)
    assert result.likelihood_ratio > 400
    assert result.lower_open and result.upper_open and result.status == "no-signal" and not result.signal
    assert fit_report(result)["u_crash_best"] is None
