"""Pins of the decision module's behaviours at their boundaries (issue 15).

Most tests use POW2, settings whose boxes and speeds are powers of two (0.25 m and 0.5 m boxes,
0.5 and 1 m/s: two boxes a second each, a default ``pass_time`` of 0.5 s), so that every distance,
time and box count below is exact in binary and a boundary is met exactly, not within rounding.

Yield probabilities at the last decision state (2, 2) are worked out by hand. From (2, 2), with
rows Y (pedestrian), columns X (vehicle), SLOW first, each tick costing tau: (S, S) -> (1, 1) and
(F, F) -> (0, 0) are crashes (-U - tau each); (S, F) -> (1, 0): Y pays -tau/2 - tau, X -tau;
(F, S) symmetric. X is indifferent when Y's P(SLOW) is p with
p (-U_X - tau) + (1 - p)(-1.5 tau) = p (-tau) + (1 - p)(-U_X - tau), so
p_Y = (U_X - tau/2) / (2 U_X - tau/2) and likewise p_X = (U_Y - tau/2) / (2 U_Y - tau/2).
Larger states are checked against the solver (:func:`chicken_traffic.solve`), a second component.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np
import pytest

from chicken_traffic import ChickenController, ChickenInputError, agent_controllers, solve
from chicken_traffic.solver import X, Y

POW2: dict[str, float] = {"vehicle_box": 0.25, "pedestrian_box": 0.5, "vehicle_fast_speed": 0.5, "pedestrian_fast_speed": 1.0}
STRAIGHT = [(0.0, 0.0), (10.0, 0.0)]
UP = (0.0, 0.4)


def p22(u_other: float, u_time: float = 1.0) -> float:
    """P(SLOW) at (2, 2) of a player whose opponent's penalty is ``u_other`` (module docstring)."""
    return (u_other - u_time / 2) / (2 * u_other - u_time / 2)


def refusal(call: Callable[..., Any], *args: Any, **kwargs: Any) -> str:
    """The whole message of the ChickenInputError ``call`` raises."""
    with pytest.raises(ChickenInputError) as caught:
        call(*args, **kwargs)
    return str(caught.value)


def no_game(d: Any) -> tuple[Any, ...]:
    return d.interesting, d.action, d.speed_multiplier, d.pedestrian_index


# --- geometry through decide: a crossing behind the vehicle ------------------------------------

def test_a_crossing_behind_the_vehicle_on_its_segment_is_no_conflict() -> None:
    """The vehicle at x = 5 of the straight path; a pedestrian crossing at x = 3 (2 m behind, on the
    same segment) is no conflict, never a game at -2 m; one crossing at x = 6 is 1 m ahead."""
    behind = ChickenController(seed=0).decide((5.0, 0.0), STRAIGHT, (3.0, -1.0), UP)
    assert no_game(behind) == (False, "FAST", 1.0, None) and behind.reason == "no-conflict"
    assert behind.vehicle_distance is None and behind.conflict_point is None and behind.vehicle_boxes is None
    ahead = ChickenController(seed=0).decide((5.0, 0.0), STRAIGHT, (6.0, -1.0), UP)
    assert ahead.vehicle_distance == pytest.approx(1.0) and ahead.conflict_point == pytest.approx((6.0, 0.0))


def test_behind_on_the_first_leg_the_next_crossing_ahead_is_played() -> None:
    """U-turn (0,0)-(8,0)-(8,4)-(0,4), vehicle at x = 5: the line x = 3 crosses behind it (arc 3) and
    again on the last leg (arc 8 + 4 + 5 = 17): 12 m ahead, the pedestrian 1 + 4 = 5 m from it."""
    u_turn = [(0.0, 0.0), (8.0, 0.0), (8.0, 4.0), (0.0, 4.0)]
    d = ChickenController(seed=0, pass_time=100.0).decide((5.0, 0.0), u_turn, (3.0, -1.0), UP)
    assert (d.vehicle_distance, d.pedestrian_distance) == pytest.approx((12.0, 5.0))
    assert d.conflict_point == pytest.approx((3.0, 4.0)) and d.reason == "game"


# --- slow_multiplier ---------------------------------------------------------------------------

@pytest.mark.parametrize("multiplier", [0.3, 1.0])
def test_a_non_default_slow_multiplier_is_the_multiplier_of_every_slow_decision(multiplier: float) -> None:
    """State (2, 2) (0.5 m and 1 m: 2 boxes each, 1 s each), P(SLOW) = 99.5 / 199.5 ~ 1/2: of 200 draws
    both actions occur (else p <= 2**-199); SLOW carries ``slow_multiplier`` exactly, FAST 1.0.
    1.0 is the top of the allowed (0, 1]: a SLOW that does not slow."""
    batch = ChickenController(seed=0, slow_multiplier=multiplier, **POW2).decide_distances(np.full(200, 0.5), np.full(200, 1.0))
    assert batch.vehicle_yield_prob[0] == pytest.approx(p22(100.0))
    slow = batch.action == "SLOW"
    assert 0 < slow.sum() < 200
    assert np.all(batch.speed_multiplier[slow] == multiplier) and np.all(batch.speed_multiplier[~slow] == 1.0)


def test_a_non_default_slow_multiplier_reaches_decide_and_decide_many() -> None:
    """Through the geometry: the crossing at x = 0.5 m (2 boxes of 0.25 m) by a pedestrian 1 m away."""
    ctl = ChickenController(seed=1, slow_multiplier=0.25, **POW2)
    singles = [ctl.decide((0.0, 0.0), STRAIGHT, (0.5, -1.0), (0.0, 1.0)) for _ in range(64)]
    many = [ctl.decide_many((0.0, 0.0), STRAIGHT, [((0.5, -1.0), (0.0, 1.0))]) for _ in range(64)]
    for decisions in (singles, many):
        assert {(d.action, d.speed_multiplier) for d in decisions} == {("SLOW", 0.25), ("FAST", 1.0)}


@pytest.mark.parametrize("value", [0.0, -0.5, 1.0000001])
def test_slow_multiplier_outside_zero_to_one_is_refused_naming_the_range(value: float) -> None:
    assert refusal(ChickenController, slow_multiplier=value) == (
        f"controller setting 'slow_multiplier' must be a number in (0, 1], got {value!r}")


# --- the horizon ---------------------------------------------------------------------------------

@pytest.mark.parametrize(
    "vehicle_distance, pedestrian_distance, boxes, reason",
    [
        (25.0, 50.0, (100, 100), "game"),  # both exactly at max_boxes = 100: played
        (25.0, 50.25, (100, 100), "game"),  # 100.5 pedestrian boxes floor to 100
        (25.25, 50.5, (101, 101), "beyond-horizon"),  # both one past
        (25.125, 50.5, (100, 101), "beyond-horizon"),  # the farther count decides: 101
        (25.25, 50.25, (101, 100), "beyond-horizon"),
    ],
)
def test_the_horizon_is_max_boxes_of_the_farther_count_inclusive(
        vehicle_distance: float, pedestrian_distance: float, boxes: tuple[int, int], reason: str) -> None:
    """Boxes are floor(distance / box): 25 / 0.25 = 100, 25.125 / 0.25 = 100.5 -> 100, 50.5 / 0.5 = 101;
    the arrival times (d / 0.5 and d / 1) differ by at most 0.25 s < 0.5 s, so only the horizon decides."""
    ctl = ChickenController(seed=0, max_boxes=100, **POW2)
    d = ctl.decide_distances([vehicle_distance], [pedestrian_distance])[0]
    assert ((d.vehicle_boxes, d.pedestrian_boxes), d.reason, d.interesting) == (boxes, reason, reason == "game")
    if reason == "game":
        assert d.game_boxes == 100
        assert d.vehicle_yield_prob == pytest.approx(solve(100.0, size=101).yield_prob[100, 100, X])
        assert ctl.solution.size == 101  # the table grows to the horizon, not beyond it
    else:
        assert (d.game_boxes, d.vehicle_yield_prob, d.action, d.speed_multiplier) == (None, None, "FAST", 1.0)


def test_the_table_grows_to_the_state_met_doubling_and_plays_the_state_at_its_old_size() -> None:
    """A fresh table holds states 0..63; state 64 (16 m and 32 m) is just outside it and is played,
    the table doubling to 128 (amortised growth); state 200 needs more than doubling: 201."""
    ctl = ChickenController(seed=0, **POW2)
    start = ctl.solution.size
    d = ctl.decide_distances([16.0], [32.0])[0]
    assert (start, d.game_boxes, ctl.solution.size) == (64, 64, 128)
    assert d.vehicle_yield_prob == pytest.approx(solve(100.0, size=65).yield_prob[64, 64, X])
    far = ChickenController(seed=0, **POW2).decide_distances([50.0], [100.0])
    assert far.game_boxes[0] == 200


def test_a_table_grown_past_its_first_size_far_beyond_doubling_has_the_size_of_the_state() -> None:
    ctl = ChickenController(seed=0, **POW2)
    ctl.decide_distances([50.0], [100.0])
    assert ctl.solution.size == 201


@pytest.mark.parametrize("boxes", [2, 64])
def test_u_time_and_the_penalties_reach_every_table(boxes: int) -> None:
    """u_crash = 3, u_time = 2: at (2, 2) P(SLOW) = (3 - 1) / (6 - 1) = 0.4 by hand (the first table);
    at 64 (a grown table) the solver's value for the same game, which differs from u_time = 1's."""
    ctl = ChickenController(seed=0, u_crash=3.0, u_time=2.0, **POW2)
    d = ctl.decide_distances([boxes / 4], [boxes / 2])[0]
    expected = 0.4 if boxes == 2 else solve(3.0, size=65, u_time=2.0).yield_prob[64, 64, X]
    assert d.game_boxes == boxes and d.vehicle_yield_prob == pytest.approx(expected)
    assert expected != pytest.approx(solve(3.0, size=65, u_time=1.0).yield_prob[boxes, boxes, X])


def test_each_players_probability_follows_the_others_penalty() -> None:
    """Vehicle 100 s, pedestrian 3 s at (2, 2): the vehicle yields with 2.5 / 5.5 = 5/11, the pedestrian
    with 99.5 / 199.5 (module docstring): the game's players are (Y, X) = (pedestrian, vehicle)."""
    d = ChickenController(u_crash=100.0, pedestrian_u_crash=3.0, **POW2).decide_distances([0.5], [1.0])[0]
    assert (d.vehicle_yield_prob, d.pedestrian_yield_prob) == pytest.approx((5 / 11, 199 / 399))


@pytest.mark.parametrize("max_boxes", [3, 20000])
def test_max_boxes_at_its_limits_is_accepted(max_boxes: int) -> None:
    assert ChickenController(max_boxes=max_boxes).config.max_boxes == max_boxes


@pytest.mark.parametrize("max_boxes", [2, 20001])
def test_max_boxes_past_its_limits_is_refused_naming_the_range(max_boxes: int) -> None:
    assert refusal(ChickenController, max_boxes=max_boxes) == (
        f"controller setting 'max_boxes' must be an integer in [3, 20000], got {max_boxes}")


# --- pass_time -------------------------------------------------------------------------------

@pytest.mark.parametrize(
    "pedestrian_distance, pass_time, reason, game_boxes",
    [
        (5.5, None, "not-interesting", None),  # 5.5 s against 5 s: a gap of exactly pass_time = 0.5 s
        (5.4375, None, "game", 10),  # 0.4375 s; 10.875 pedestrian boxes: n = min(10, 10)
        (4.5, None, "not-interesting", None),  # the pedestrian first by 0.5 s
        (4.5625, None, "game", 9),  # 9.125 pedestrian boxes: n = min(10, 9)
        (7.0, 2.0, "not-interesting", None),  # an explicit pass_time: exactly 2 s
        (6.75, 2.0, "game", 10),
        (5.5, "boxes", "not-interesting", None),  # "boxes" is the default, 0.5 s
        (5.4375, "boxes", "game", 10),
    ],
)
def test_a_game_needs_arrival_times_strictly_closer_than_pass_time(
        pedestrian_distance: float, pass_time: float | str | None, reason: str, game_boxes: int | None) -> None:
    """The vehicle 2.5 m at 0.5 m/s: 5 s and 10 boxes; the pedestrian's distance at 1 m/s is its time."""
    d = ChickenController(seed=0, pass_time=pass_time, **POW2).decide_distances([2.5], [pedestrian_distance])[0]
    assert (d.vehicle_time, d.pedestrian_time) == (5.0, pedestrian_distance)
    assert (d.reason, d.interesting) == (reason, reason == "game")
    assert d.game_boxes == game_boxes


def test_distances_of_zero_are_accepted_and_play_the_last_decision_state() -> None:
    """Both at the conflict point: boxes (0, 0), raised to the last decision state (2, 2)."""
    d = ChickenController(seed=0, **POW2).decide_distances([0.0], [0.0])[0]
    assert (d.vehicle_boxes, d.pedestrian_boxes, d.game_boxes, d.reason) == (0, 0, 2, "game")
    assert d.vehicle_yield_prob == pytest.approx(p22(100.0))


# --- decide_many's reason ------------------------------------------------------------------------

FAR_PATH = [(0.0, 0.0), (100.0, 0.0)]
BEYOND = ((10.0, -20.0), UP)
"""Crossing at x = 10: 125 vehicle boxes, 100 pedestrian boxes, 50 s each: beyond max_boxes = 100."""
NEAR_APART = ((2.0, -1.0), UP)
"""Crossing at x = 2: the vehicle in 10 s, the pedestrian in 2.5 s: not interesting."""
FAR_APART = ((20.0, -1.0), UP)
"""Crossing at x = 20: 100 s against 2.5 s: not interesting, later than BEYOND's 50 s."""
STANDING = ((2.0, -1.0), (0.0, 0.01))
AWAY = ((2.0, -1.0), (0.0, -0.4))
PLAYED = ((2.0, -4.0), UP)
"""Crossing at x = 2: 10 s for both: a game."""


@pytest.mark.parametrize(
    "pedestrians, reason",
    [
        ([], "no-conflict"),
        ([STANDING], "pedestrian-stationary"),
        ([AWAY], "no-conflict"),
        ([NEAR_APART], "not-interesting"),
        ([BEYOND], "beyond-horizon"),
        ([BEYOND, NEAR_APART], "not-interesting"),  # the most urgent conflict (10 s) says why
        ([FAR_APART, BEYOND], "beyond-horizon"),  # 50 s before 100 s
        ([STANDING, AWAY], "pedestrian-stationary"),  # no conflict at all: the first pedestrian's
        ([AWAY, STANDING], "no-conflict"),
        ([STANDING, FAR_APART], "not-interesting"),  # a conflict is a better reason than none
    ],
)
def test_decide_many_without_a_game_says_why(pedestrians: list, reason: str) -> None:
    d = ChickenController(seed=0, max_boxes=100).decide_many((0.0, 0.0), FAR_PATH, pedestrians)
    assert (no_game(d), d.reason) == ((False, "FAST", 1.0, None), reason)
    assert (d.vehicle_distance, d.game_boxes, d.vehicle_yield_prob) == (None, None, None)


def test_decide_many_with_a_game_says_game_and_which_pedestrian() -> None:
    d = ChickenController(seed=0, max_boxes=100).decide_many((0.0, 0.0), FAR_PATH, [AWAY, BEYOND, PLAYED, NEAR_APART])
    assert (d.reason, d.interesting, d.pedestrian_index, d.vehicle_distance) == ("game", True, 2, pytest.approx(2.0))


# --- a pedestrian's speed at min_pedestrian_speed ------------------------------------------------

@pytest.mark.parametrize("speed, reason", [(0.25, "not-interesting"), (0.2499, "pedestrian-stationary")])
def test_a_pedestrian_exactly_at_min_pedestrian_speed_walks(speed: float, reason: str) -> None:
    """min_pedestrian_speed 0.25 m/s: at 0.25 the heading is predicted (a conflict, 1 m at 0.25 m/s is
    4 s against the vehicle's 10 s), below it the pedestrian is standing."""
    d = ChickenController(min_pedestrian_speed=0.25).decide((0.0, 0.0), STRAIGHT, (2.0, -1.0), (0.0, speed))
    assert d.reason == reason


# --- batches: the no-conflict representation, per-pair vehicles and paths ------------------------

def test_a_batch_marks_missing_values_minus_one_and_nan_and_its_items_none() -> None:
    """Pair 0 walks away (no conflict), pair 1 is 2.5 s against 10 s (measured, no game), pair 2 plays."""
    batch = ChickenController(seed=0).decide_batch((0.0, 0.0), STRAIGHT, [(2.0, -1.0), (2.0, -1.0), (2.0, -4.0)],
                                                   [(0.0, -0.4), UP, UP])
    assert batch.reason.tolist() == ["no-conflict", "not-interesting", "game"]
    np.testing.assert_array_equal(batch.vehicle_boxes, [-1, 25, 25])  # 2 m of 0.08 m boxes
    np.testing.assert_array_equal(batch.pedestrian_boxes, [-1, 5, 20])
    np.testing.assert_array_equal(batch.game_boxes, [-1, -1, 20])
    assert np.isnan(batch.vehicle_distance[0]) and np.isnan(batch.vehicle_yield_prob[:2]).all()
    assert batch.conflict_point.shape == (3, 2) and np.isnan(batch.conflict_point[0]).all()
    first, second = batch[0], batch[1]
    assert (first.vehicle_boxes, first.pedestrian_boxes, first.game_boxes, first.conflict_point) == (None, None, None, None)
    assert (second.vehicle_boxes, second.game_boxes, second.conflict_point) == (25, None, pytest.approx((2.0, 0.0)))


def test_known_distances_have_no_conflict_point_and_nan_pairs_no_conflict() -> None:
    batch = ChickenController(seed=0, **POW2).decide_distances([0.5, np.nan], [1.0, 1.0])
    assert batch.conflict_point.shape == (2, 2) and np.isnan(batch.conflict_point).all()
    assert batch.reason.tolist() == ["game", "no-conflict"] and batch.vehicle_boxes.tolist() == [2, -1]
    assert batch[0].conflict_point is None and batch[1].vehicle_boxes is None


def test_each_pair_of_a_batch_has_its_own_vehicle_position() -> None:
    """Vehicles at x = 0 and x = 4, both pedestrians crossing at x = 6: 6 m and 2 m."""
    batch = ChickenController().decide_batch([(0.0, 0.0), (4.0, 0.0)], STRAIGHT, [(6.0, -1.0), (6.0, -1.0)], [UP, UP])
    np.testing.assert_allclose(batch.vehicle_distance, [6.0, 2.0])


def test_an_array_of_paths_gives_each_pair_its_path() -> None:
    """(K, M, 2) = (2, 3, 2): east along y = 0 and north along x = 0; crossings 2 m along each."""
    paths = np.array([[(0.0, 0.0), (4.0, 0.0), (8.0, 0.0)], [(0.0, 0.0), (0.0, 4.0), (0.0, 8.0)]])
    batch = ChickenController().decide_batch((0.0, 0.0), paths, [(2.0, -1.0), (-1.0, 2.0)], [(0.0, 1.0), (1.0, 0.0)])
    np.testing.assert_allclose(batch.vehicle_distance, [2.0, 2.0])
    np.testing.assert_allclose(batch.conflict_point, [(2.0, 0.0), (0.0, 2.0)])


def test_a_path_along_the_diagonal_is_a_path() -> None:
    """(0,0)-(8,8): its points have x == y, but it has length. The line x = 4 crosses it at (4, 4),
    arc 4 * sqrt(2)."""
    d = ChickenController().decide((0.0, 0.0), [(0.0, 0.0), (8.0, 8.0)], (4.0, 0.0), UP)
    assert d.vehicle_distance == pytest.approx(4 * 2**0.5) and d.pedestrian_distance == pytest.approx(4.0)


def test_the_largest_pedestrian_speed_is_accepted() -> None:
    """1000 m/s is the limit itself (|value| <= 1000)."""
    d = ChickenController().decide((0.0, 0.0), STRAIGHT, (2.0, -1.0), (0.0, 1000.0))
    assert d.reason == "not-interesting" and d.pedestrian_distance == pytest.approx(1.0)


# --- decide_distances with each pair's own penalty -----------------------------------------------

def test_own_penalties_play_each_pairs_symmetric_game() -> None:
    """State (2, 2) for three pairs: each plays the symmetric game of its own penalty, whatever the
    config's (100 s): (U - 1/2) / (2U - 1/2) = 5/11 for 3 s, 199/399 for 100 s, 0.25 for 0.75 s."""
    batch = ChickenController(seed=0, **POW2).decide_distances([0.5] * 3, [1.0] * 3, u_crash=[3.0, 100.0, 0.75])
    np.testing.assert_allclose(batch.vehicle_yield_prob, [5 / 11, 199 / 399, 0.25])
    np.testing.assert_allclose(batch.pedestrian_yield_prob, [5 / 11, 199 / 399, 0.25])
    one = ChickenController(seed=0, **POW2).decide_distances([0.5, 0.5], [1.0, 1.0], u_crash=3.0)
    np.testing.assert_allclose(one.vehicle_yield_prob, [5 / 11] * 2)


def test_own_penalties_at_several_states_and_a_grown_state_later() -> None:
    """States 10, 2, 5, 3 with penalties 3, 100, 3, 100: each pair's own (state, penalty), in order;
    a later, larger state (12) of a penalty already met is played on a grown table."""
    ctl = ChickenController(seed=0, role="pedestrian", **POW2)
    states = np.array([10, 2, 5, 3])
    batch = ctl.decide_distances(states / 4, states / 2, u_crash=[3.0, 100.0, 3.0, 100.0])
    np.testing.assert_array_equal(batch.game_boxes, states)
    tables = {u: solve(u, size=13).yield_prob for u in (3.0, 100.0)}
    expected = [tables[u][n, n, Y] for n, u in zip(states, (3.0, 100.0, 3.0, 100.0))]
    np.testing.assert_allclose(batch.pedestrian_yield_prob, expected)
    assert expected[1] == pytest.approx(p22(100.0))
    later = ctl.decide_distances([3.0], [6.0], u_crash=3.0)
    assert later.pedestrian_yield_prob[0] == pytest.approx(tables[3.0][12, 12, Y])


def test_own_penalties_are_played_at_the_configs_u_time() -> None:
    """u_time = 2 with an own penalty of 3 s at (2, 2): (3 - 1) / (6 - 1) = 0.4 (5/11 at u_time 1)."""
    batch = ChickenController(seed=0, u_time=2.0, **POW2).decide_distances([0.5], [1.0], u_crash=3.0)
    assert batch.vehicle_yield_prob[0] == pytest.approx(0.4)


def test_own_penalties_at_a_single_state_of_two() -> None:
    """The smallest state asked for, (2, 2), on its own (a table of the minimum size 3)."""
    batch = ChickenController(seed=0, **POW2).decide_distances([0.25], [0.5], u_crash=[3.0])
    assert (batch.game_boxes[0], batch.vehicle_yield_prob[0]) == (2, pytest.approx(5 / 11))


@pytest.mark.parametrize(
    "u_crash, message",
    [
        (0.0, "u_crash must be finite penalties > 0 (s)"),
        (-3.0, "u_crash must be finite penalties > 0 (s)"),
        (np.nan, "u_crash must be finite penalties > 0 (s)"),
        ([1.0, np.inf], "u_crash must be finite penalties > 0 (s)"),
        ([1.0, 2.0, 3.0], "u_crash must be one penalty or 2 (one per pair), got [1.0, 2.0, 3.0]"),
        ("x", "u_crash must be one penalty or 2 (one per pair), got 'x'"),
    ],
)
def test_own_penalties_that_are_not_positive_numbers_are_refused(u_crash: Any, message: str) -> None:
    assert refusal(ChickenController(**POW2).decide_distances, [0.5, 0.5], [1.0, 1.0], u_crash=u_crash) == message


# --- refusals: the whole message, naming the input -------------------------------------------------

LIMIT = "[0, 1e+07] m or NaN"


@pytest.mark.parametrize(
    "vehicle, pedestrian, message",
    [
        ([2e7], [1.0], f"vehicle_distance must be a 1-D array of distances in {LIMIT}"),
        ([1.0], [-0.5], f"pedestrian_distance must be a 1-D array of distances in {LIMIT}"),
        ([1.0], [np.inf], f"pedestrian_distance must be a 1-D array of distances in {LIMIT}"),
        ([[1.0]], [1.0], f"vehicle_distance must be a 1-D array of distances in {LIMIT}"),
        (["a"], [1.0], "vehicle_distance must be numbers in metres, got ['a']"),
        ([1.0], ["a"], "pedestrian_distance must be numbers in metres, got ['a']"),
        ([1.0], [1.0, 2.0], "vehicle_distance has 1 values, pedestrian_distance 2"),
    ],
)
def test_known_distances_are_refused_naming_them(vehicle: Any, pedestrian: Any, message: str) -> None:
    assert refusal(ChickenController().decide_distances, vehicle, pedestrian) == message


def batch_refusal(vehicle: Any = (0.0, 0.0), paths: Any = STRAIGHT, pedestrians: Any = ((2.0, -1.0), (2.0, -1.0)),
                  velocities: Any = (UP, UP)) -> str:
    return refusal(ChickenController().decide_batch, vehicle, paths, pedestrians, velocities)


@pytest.mark.parametrize(
    "inputs, message",
    [
        ({"pedestrians": ("a", "b")}, "pedestrian position must be numbers (x, y) in metres, got ('a', 'b')"),
        ({"pedestrians": ((np.nan, 0.0), (2.0, -1.0))}, "pedestrian position contains NaN or infinite values"),
        ({"velocities": (UP,)}, "pedestrian velocity has 1 rows, expected 2 (one per pair)"),
        ({"velocities": (UP, (0.0, 1000.5))}, "pedestrian velocity has magnitudes above 1000; allowed: |value| <= 1000"),
        ({"vehicle": (np.inf, 0.0)}, "vehicle position contains NaN or infinite values"),
        ({"vehicle": np.zeros((3, 2))}, "vehicle position has 3 rows, expected 1 or 2 (one per pair)"),
        ({"paths": [(0.0, 0.0)]}, "vehicle path has 1 point(s); at least 2 are needed"),
        ({"paths": [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0)]}, "vehicle path must be a list of (x, y) points in metres, got shape (2, 3)"),
        ({"paths": [(1.0, 2.0), (1.0, 2.0)]}, "vehicle path has zero length: all its points are the same"),
        ({"paths": [[(0.0, 0.0), (8.0, 0.0)], [(0.0, 0.0)]]}, "vehicle path 1 has 1 point(s); at least 2 are needed"),
        ({"paths": [[("a", "b"), ("c", "d")], [(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)]]},
         "vehicle path 0 must be a list of (x, y) points in metres"),
        ({"paths": [[(0.0, 0.0), (8.0, 0.0)], [(0.0, 0.0), (4.0, 0.0), (8.0, 0.0)], [(0.0, 0.0), (1.0, 0.0)]]},
         "vehicle paths must be one path or 2 paths of (x, y) points"),
        ({"paths": np.zeros((3, 2, 2))}, "vehicle paths must be one path (M, 2) or 2 paths (K, M, 2), got shape (3, 2, 2)"),
        ({"paths": np.ones((2, 2, 2, 2))}, "vehicle paths must be one path (M, 2) or 2 paths (K, M, 2), got shape (2, 2, 2, 2)"),
        ({"paths": np.array([[(0.0, 0.0), (1.0, 0.0)], [(1.0, 2.0), (1.0, 2.0)]])},
         "vehicle paths has zero length: all its points are the same"),
        ({"paths": np.array([[(0.0, 0.0), (1.0, 0.0)], [(np.nan, 2.0), (1.0, 2.0)]])}, "vehicle paths contains NaN or infinite values"),
    ],
)
def test_bad_batch_inputs_are_refused_with_the_whole_message(inputs: dict[str, Any], message: str) -> None:
    assert batch_refusal(**inputs) == message


def test_a_single_decision_refuses_several_or_ragged_pedestrians() -> None:
    ctl = ChickenController()
    assert refusal(ctl.decide, (0.0, 0.0), STRAIGHT, [(2.0, -1.0), (3.0, -1.0)], UP) == (
        "pedestrian position must be one (x, y) pair; use decide_many or decide_batch for several")
    assert refusal(ctl.decide, (0.0, 0.0), STRAIGHT, [(2.0, -1.0), (3.0,)], UP) == (
        "pedestrian position must be numbers (x, y) in metres, got [(2.0, -1.0), (3.0,)]")
    assert refusal(ctl.decide, (0.0, 0.0), [("a", "b"), ("c", "d")], (2.0, -1.0), UP) == (
        "vehicle paths must be one path or 1 paths of (x, y) points")


def test_decide_many_refusals_name_what_was_given() -> None:
    ctl = ChickenController()
    assert refusal(ctl.decide_many, (0.0, 0.0), STRAIGHT, 5) == "pedestrians must be a list of (position, velocity) pairs, got 5"
    assert refusal(ctl.decide_many, (0.0, 0.0), STRAIGHT, [((2.0, -1.0),)]) == "pedestrians must be a list of (position, velocity) pairs"


@pytest.mark.parametrize(
    "settings, message",
    [
        ({"role": "cyclist"}, "controller setting 'role' must be one of vehicle, pedestrian, got 'cyclist'"),
        ({"seed": -1}, "controller setting 'seed' must be an integer >= 0 or None, got -1"),
        ({"colour": "red", "size": 3}, "unknown controller setting(s) colour, size; allowed: u_crash, pedestrian_u_crash, u_time, "
         "vehicle_fast_speed, pedestrian_fast_speed, vehicle_box, pedestrian_box, pass_time, slow_multiplier, "
         "min_pedestrian_speed, max_boxes, role, seed"),
    ],
)
def test_bad_settings_are_refused_with_the_whole_message(settings: dict[str, Any], message: str) -> None:
    assert refusal(ChickenController, **settings) == message


# --- agent_controllers -------------------------------------------------------------------------------

def test_agent_controllers_pass_penalties_seeds_and_settings_to_both() -> None:
    """Non-default everything: 20 s and 3 s, seeds 5 and 6, slow_multiplier 0.25, max_boxes 50. Each
    controller draws as a controller built by hand with the same settings and seed."""
    vehicle, pedestrian = agent_controllers(20.0, 3.0, vehicle_seed=5, pedestrian_seed=6, slow_multiplier=0.25, max_boxes=50)
    assert (vehicle.config.penalties, pedestrian.config.penalties) == ((20.0, 20.0), (3.0, 3.0))
    assert (vehicle.config.role, pedestrian.config.role) == ("vehicle", "pedestrian")
    for ctl in (vehicle, pedestrian):
        assert (ctl.config.slow_multiplier, ctl.config.max_boxes) == (0.25, 50)
    by_hand = (ChickenController(u_crash=20.0, seed=5, slow_multiplier=0.25, max_boxes=50),
               ChickenController(u_crash=3.0, role="pedestrian", seed=6, slow_multiplier=0.25, max_boxes=50))
    distances = (np.full(100, 1.2), np.full(100, 2.4))
    for ctl, reference in zip((vehicle, pedestrian), by_hand):
        np.testing.assert_array_equal(ctl.decide_distances(*distances).action, reference.decide_distances(*distances).action)
    shared = agent_controllers(20.0, 3.0, beliefs="shared")
    assert [c.config.penalties for c in shared] == [(3.0, 20.0), (3.0, 20.0)]


def test_agent_controllers_refuse_unknown_beliefs_naming_them() -> None:
    assert refusal(agent_controllers, 100.0, 3.0, beliefs="telepathic") == "beliefs must be one of own, shared, got 'telepathic'"
