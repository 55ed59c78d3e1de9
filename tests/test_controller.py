import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from chicken_traffic import ChickenController, ChickenInputError, agent_controllers, body_pass_time, solve
from chicken_traffic.solver import X, Y

STRAIGHT = [(0.0, 0.0), (10.0, 0.0)]


def crossing(controller, pedestrian_xy, velocity=(0.0, 0.4), vehicle_xy=(0.0, 0.0), path=STRAIGHT):
    return controller.decide(vehicle_xy=vehicle_xy, vehicle_path=path, pedestrian_xy=pedestrian_xy, pedestrian_velocity=velocity)


def test_straight_crossing_geometry_boxes_and_times():
    d = crossing(ChickenController(seed=0), (2.0, -4.0))
    assert d.conflict_point == pytest.approx((2.0, 0.0))
    assert (d.vehicle_distance, d.pedestrian_distance) == pytest.approx((2.0, 4.0))
    assert (d.vehicle_time, d.pedestrian_time) == pytest.approx((10.0, 10.0))  # 0.2 and 0.4 m/s at FAST
    assert (d.vehicle_boxes, d.pedestrian_boxes) == (25, 20)  # 0.08 m and 0.2 m boxes
    assert d.interesting and d.reason == "game"
    assert d.game_boxes == 20  # the more urgent count: state (20, 20)
    table = solve(100.0, size=21).yield_prob
    assert d.vehicle_yield_prob == pytest.approx(table[20, 20, X])
    assert d.pedestrian_yield_prob == pytest.approx(table[20, 20, Y])


def test_pass_time_default_follows_from_boxes_and_speeds():
    ctl = ChickenController()
    assert ctl.config.effective_pass_time == pytest.approx(max(0.08 / 0.2, 0.2 / 0.4)) == pytest.approx(0.5)
    custom = ChickenController(vehicle_box=0.5, vehicle_fast_speed=0.5)
    assert custom.config.effective_pass_time == pytest.approx(1.0)
    assert ChickenController(pass_time=2.0).config.effective_pass_time == 2.0


def test_arrival_times_apart_by_pass_time_are_not_interesting():
    ctl = ChickenController(seed=0)
    # vehicle needs 10 s to x = 2; the pedestrian arrives 0.45 s and 0.55 s later
    assert crossing(ctl, (2.0, -4.18)).interesting
    late = crossing(ctl, (2.0, -4.22))
    assert not late.interesting and late.reason == "not-interesting"
    assert late.action == "FAST" and late.speed_multiplier == 1.0 and late.vehicle_time == pytest.approx(10.0)


def test_curved_path_uses_arc_length():
    # quarter circle of radius 5 from (0, 0) heading +x, turning left to (5, 5)
    angles = np.linspace(-np.pi / 2, 0, 200)
    arc = np.column_stack([5 * np.cos(angles), 5 + 5 * np.sin(angles)])
    # pedestrian walks along +x on y = 5 - 5 cos(45 deg): meets the arc at its midpoint
    y_mid = 5 - 5 * np.cos(np.pi / 4)
    d = crossing(ChickenController(), (0.0, y_mid), velocity=(0.4, 0.0), path=arc)
    assert d.conflict_point == pytest.approx((5 * np.sin(np.pi / 4), y_mid), abs=1e-3)
    assert d.vehicle_distance == pytest.approx(5 * np.pi / 4, rel=1e-4)  # chord polyline of 200 points
    assert d.pedestrian_distance == pytest.approx(5 * np.sin(np.pi / 4), abs=1e-3)


def test_vehicle_slightly_off_its_path_measures_from_its_closest_path_point():
    on = crossing(ChickenController(), (4.0, -2.0))
    off = crossing(ChickenController(), (4.0, -2.0), vehicle_xy=(1.0, 0.15))
    assert off.vehicle_distance == pytest.approx(on.vehicle_distance - 1.0)


def test_curved_path_takes_the_first_crossing_along_the_path():
    # a U-turn: the pedestrian's line crosses the path twice, at x = 3 on both legs
    u_turn = [(0.0, 0.0), (6.0, 0.0), (6.0, 4.0), (0.0, 4.0)]
    d = crossing(ChickenController(), (3.0, -2.0), path=u_turn)
    assert d.conflict_point == pytest.approx((3.0, 0.0))
    assert d.vehicle_distance == pytest.approx(3.0)
    d_second = crossing(ChickenController(), (3.0, -2.0), vehicle_xy=(6.0, 1.0), path=u_turn)
    assert d_second.conflict_point == pytest.approx((3.0, 4.0))
    assert d_second.vehicle_distance == pytest.approx(3.0 + 3.0)


@pytest.mark.parametrize(
    "pedestrian_xy, velocity, why",
    [
        ((2.0, -4.0), (0.0, -0.4), "walking away"),
        ((2.0, -4.0), (0.4, 0.0), "parallel to the path"),
        ((-2.0, -1.0), (0.0, 0.4), "conflict behind the vehicle"),
        ((12.0, -1.0), (0.0, 0.4), "beyond the path's end"),
    ],
)
def test_no_conflict_means_fast(pedestrian_xy, velocity, why):
    d = crossing(ChickenController(seed=1), pedestrian_xy, velocity)
    assert (d.interesting, d.action, d.speed_multiplier, d.reason) == (False, "FAST", 1.0, "no-conflict"), why
    assert d.conflict_point is None and d.vehicle_yield_prob is None


def test_standing_pedestrian_has_no_heading_and_no_game():
    d = crossing(ChickenController(), (2.0, -0.2), velocity=(0.0, 0.01))
    assert not d.interesting and d.reason == "pedestrian-stationary"


def test_within_the_crash_boxes_the_last_decision_state_is_played():
    d = crossing(ChickenController(), (0.05, -0.1))
    assert d.interesting and (d.vehicle_boxes, d.pedestrian_boxes) == (0, 0) and d.game_boxes == 2


def test_table_grows_lazily_for_far_conflicts():
    ctl = ChickenController(seed=0)
    start = ctl.solution.size
    d = crossing(ctl, (60.0, -120.0), path=[(0.0, 0.0), (100.0, 0.0)])  # 300 s away for both: 600 boxes
    assert d.interesting and d.game_boxes == 600
    assert ctl.solution.size > 600 > start
    assert 0 <= d.vehicle_yield_prob <= 1


def test_beyond_the_horizon_no_game():
    d = crossing(ChickenController(max_boxes=100), (60.0, -120.0), path=[(0.0, 0.0), (100.0, 0.0)])
    assert not d.interesting and d.reason == "beyond-horizon" and d.action == "FAST"


def test_same_seed_same_decisions_and_other_seeds_differ():
    def actions(seed):
        ctl = ChickenController(seed=seed)
        return [crossing(ctl, (0.9, -1.8)).action for _ in range(200)]

    assert actions(7) == actions(7)
    assert actions(7) != actions(8)


@pytest.mark.parametrize("role, column", [("vehicle", "vehicle_yield_prob"), ("pedestrian", "pedestrian_yield_prob")])
def test_share_of_slow_draws_matches_the_drawn_players_yield_probability(role, column):
    # unequal penalties make the two players' probabilities differ
    ctl = ChickenController(u_crash=100.0, pedestrian_u_crash=3.0, role=role, seed=3)
    n = 40_000
    batch = ctl.decide_distances(np.full(n, 1.2), np.full(n, 2.4))  # 6 s each: 15 and 12 boxes, state (12, 12)
    p = getattr(batch, column)[0]
    assert np.all(batch.interesting) and 0.05 < p < 0.95
    share = np.mean(batch.action == "SLOW")
    assert abs(share - p) < 4 * math.sqrt(p * (1 - p) / n)
    np.testing.assert_array_equal(batch.speed_multiplier == 0.5, batch.action == "SLOW")


def test_decide_many_plays_the_earliest_vehicle_arrival():
    ctl = ChickenController(seed=0)
    pedestrians = [((2.0, -4.0), (0.0, 0.4)), ((1.0, -2.0), (0.0, 0.4)), ((1.0, 2.0), (0.0, 0.4)), ((0.5, -1.0), (0.0, -0.4))]
    d = ctl.decide_many((0.0, 0.0), STRAIGHT, pedestrians)
    assert d.pedestrian_index == 1 and d.interesting and d.vehicle_distance == pytest.approx(1.0)
    none = ctl.decide_many((0.0, 0.0), STRAIGHT, [((0.5, -1.0), (0.0, -0.4))])
    assert none.pedestrian_index is None and not none.interesting and none.action == "FAST"
    assert not ctl.decide_many((0.0, 0.0), STRAIGHT, []).interesting


def test_batch_agrees_with_single_decisions():
    rng = np.random.default_rng(0)
    k = 300
    pedestrians, velocities = rng.uniform(-6, 6, (k, 2)), rng.normal(0, 0.4, (k, 2))
    paths = [np.array([(0.0, 0.0), (4.0, 0.0), (8.0, float(rng.uniform(-3, 3))), (9.0, 5.0)])[: int(rng.integers(2, 5))] for _ in range(k)]
    batch = ChickenController(seed=0, pass_time=8.0).decide_batch((0.0, 0.0), paths, pedestrians, velocities)
    assert 10 < batch.interesting.sum() < k
    single = ChickenController(seed=0, pass_time=8.0)
    for i in range(k):
        d = single.decide((0.0, 0.0), paths[i], pedestrians[i], velocities[i])
        b = batch[i]
        # one uniform draw per interesting pair, in order: the same stream decides the same
        assert (d.interesting, d.reason, d.vehicle_boxes, d.pedestrian_boxes, d.game_boxes, d.action) == (
            b.interesting, b.reason, b.vehicle_boxes, b.pedestrian_boxes, b.game_boxes, b.action)
        assert d.vehicle_distance == pytest.approx(b.vehicle_distance)


@pytest.mark.parametrize(
    "kwargs, named",
    [
        ({"vehicle_xy": (math.nan, 0.0)}, "vehicle position"),
        ({"pedestrian_xy": (0.0, math.inf)}, "pedestrian position"),
        ({"pedestrian_velocity": (math.nan, 0.4)}, "pedestrian velocity"),
        ({"vehicle_path": []}, "vehicle path"),
        ({"vehicle_path": [(0.0, 0.0)]}, "vehicle path"),
        ({"vehicle_path": [(1.0, 1.0), (1.0, 1.0)]}, "zero length"),
        ({"vehicle_path": [(0.0, 0.0), (math.nan, 1.0)]}, "vehicle path"),
        ({"vehicle_path": "north"}, "vehicle path"),
        ({"pedestrian_xy": (1.0, 2.0, 3.0)}, "pedestrian position"),
        ({"pedestrian_velocity": (1e9, 0.0)}, "pedestrian velocity"),
    ],
)
def test_bad_inputs_raise_the_package_error_naming_them(kwargs, named):
    args = {"vehicle_xy": (0.0, 0.0), "vehicle_path": STRAIGHT, "pedestrian_xy": (2.0, -4.0), "pedestrian_velocity": (0.0, 0.4), **kwargs}
    with pytest.raises(ChickenInputError, match=named):
        ChickenController().decide(**args)


@pytest.mark.parametrize(
    "setting",
    [{"vehicle_fast_speed": 0.0}, {"pedestrian_fast_speed": -1.0}, {"vehicle_box": math.nan}, {"u_crash": 0.0},
     {"slow_multiplier": 1.5}, {"role": "cyclist"}, {"max_boxes": 2}, {"seed": -1}, {"pass_time": 0.0}, {"colour": "red"}],
)
def test_bad_settings_raise_the_package_error_naming_them(setting):
    with pytest.raises(ChickenInputError, match=next(iter(setting))):
        ChickenController(**setting)


def test_default_config_lists_every_setting_and_round_trips():
    config = ChickenController.default_config()
    assert config["u_crash"] == 100.0 and config["pass_time"] is None and config["vehicle_box"] == 0.08
    assert ChickenController(**config).config == ChickenController().config


def test_distances_form_rejects_negative_distances():
    with pytest.raises(ChickenInputError, match="vehicle_distance"):
        ChickenController().decide_distances([-1.0], [1.0])


finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
point = st.tuples(finite, finite)
modest = st.floats(-50, 50)
modest_point = st.tuples(modest, modest)


def check_decision(d):
    assert d.speed_multiplier in (0.5, 1.0)
    assert d.action == ("SLOW" if d.speed_multiplier == 0.5 else "FAST")
    for p in (d.vehicle_yield_prob, d.pedestrian_yield_prob):
        assert p is None or 0.0 <= p <= 1.0
    assert d.interesting or d.action == "FAST"


@given(vehicle=point, path=st.lists(point, min_size=0, max_size=6), pedestrian=point, velocity=point)
def test_any_finite_input_gives_a_decision_or_the_package_error(vehicle, path, pedestrian, velocity):
    try:
        d = ChickenController(seed=0).decide(vehicle, path, pedestrian, velocity)
    except ChickenInputError:
        return
    check_decision(d)


@given(vehicle=modest_point, path=st.lists(modest_point, min_size=2, max_size=6), pedestrian=modest_point,
       velocity=st.tuples(st.floats(-2, 2), st.floats(-2, 2)), seed=st.integers(0, 2**32))
def test_realistic_inputs_always_decide_within_the_invariants(vehicle, path, pedestrian, velocity, seed):
    try:
        d = ChickenController(seed=seed).decide(vehicle, path, pedestrian, velocity)
    except ChickenInputError as exc:
        assert "zero length" in str(exc)
        return
    check_decision(d)
    if d.interesting:
        assert abs(d.vehicle_time - d.pedestrian_time) < 0.5 and d.game_boxes >= 2


def test_agents_with_own_beliefs_each_play_their_symmetric_game():
    vehicle, pedestrian = agent_controllers(100.0, 3.0, vehicle_seed=1, pedestrian_seed=2)
    by_vehicle, by_pedestrian = (c.decide_distances([1.2], [2.4]) for c in (vehicle, pedestrian))
    n = int(by_vehicle.game_boxes[0])
    assert by_vehicle.vehicle_yield_prob[0] == pytest.approx(solve(100.0, size=n + 1).yield_prob[n, n, X])
    assert by_pedestrian.pedestrian_yield_prob[0] == pytest.approx(solve(3.0, size=n + 1).yield_prob[n, n, Y])
    assert (vehicle.config.role, pedestrian.config.role) == ("vehicle", "pedestrian")


def test_agents_with_shared_beliefs_play_one_asymmetric_game():
    vehicle, pedestrian = agent_controllers(100.0, 3.0, beliefs="shared")
    assert vehicle.config.penalties == pedestrian.config.penalties == (3.0, 100.0)
    with pytest.raises(ChickenInputError, match="beliefs"):
        agent_controllers(100.0, 3.0, beliefs="telepathic")


def test_body_pass_time_is_half_the_two_occupancy_windows():
    # a 4.5 m x 1.8 m car at 13.89 m/s, a 0.48 m person at 1.3 m/s
    expected = ((4.5 + 0.48) / 13.89 + (1.8 + 0.48) / 1.3) / 2
    assert body_pass_time(4.5, 1.8, 0.48, 13.89, 1.3) == pytest.approx(expected)
    with pytest.raises(ChickenInputError, match="vehicle_fast_speed"):
        body_pass_time(4.5, 1.8, 0.48, 0.0, 1.3)


@pytest.mark.parametrize(
    "setting, message",
    [
        ({"u_crash": 10**400}, r"controller setting 'u_crash' must be a number in \(0, 1e\+300\] s, got 10000"),
        ({"u_crash": 1.7e308}, r"controller setting 'u_crash' must be a number in \(0, 1e\+300\] s, got 1.7e\+308"),
        ({"pedestrian_u_crash": math.inf}, r"controller setting 'pedestrian_u_crash' must be a number in \(0, 1e\+300\] s or None, got inf"),
        ({"vehicle_box": 1e-300}, r"controller setting 'vehicle_box' must be a number in \[1e-06, 1e\+07\] m, got 1e-300"),
        ({"pedestrian_box": 10**400}, r"controller setting 'pedestrian_box' must be a number in \[1e-06, 1e\+07\] m"),
        ({"vehicle_fast_speed": 1e-300}, r"controller setting 'vehicle_fast_speed' must be a number in \[1e-06, 1000\] m/s"),
        ({"u_time": True}, r"controller setting 'u_time' must be a number in \(0, 1e\+300\] s, got True"),
        ({"min_pedestrian_speed": 10**400}, r"controller setting 'min_pedestrian_speed' must be a number in \[0, 1000\] m/s"),
        ({"max_boxes": 10**400}, r"controller setting 'max_boxes' must be an integer in \[3, 20000\], got 1000"),
    ],
)
def test_numbers_outside_their_range_are_refused_naming_it(setting, message):
    with pytest.raises(ChickenInputError, match=message):
        ChickenController(**setting)


def test_the_smallest_boxes_still_count_exactly():
    """At the smallest box, 1 um, the largest distance decided, 1e7 m, is 1e13 boxes: an exact int64
    (1e-300 m boxes made it -9223372036854775808 and played a game)."""
    controller = ChickenController(vehicle_box=1e-6, pedestrian_box=1e-6, vehicle_fast_speed=0.4, pedestrian_fast_speed=0.4)
    decision = controller.decide_distances([1e7, 0.5], [1e7, 0.5])
    assert decision.vehicle_boxes.tolist() == [10**13, 500_000] and decision.reason.tolist() == ["beyond-horizon", "beyond-horizon"]


@pytest.mark.parametrize("pedestrians", [None, 5, "ab"])
def test_decide_many_refuses_what_is_not_a_list_of_pedestrians(pedestrians):
    with pytest.raises(ChickenInputError, match="pedestrians must be a list of \\(position, velocity\\) pairs, got"):
        ChickenController().decide_many((0.0, 0.0), STRAIGHT, pedestrians)


def test_decide_many_takes_an_array_of_pedestrians_as_a_list():
    pedestrians = [((2.0, -2.0), (0.0, 0.4)), ((2.0, -4.0), (0.0, 0.4))]  # the second is the interesting one
    from_list = ChickenController(seed=0).decide_many((0.0, 0.0), STRAIGHT, pedestrians)
    assert from_list.pedestrian_index == 1
    assert ChickenController(seed=0).decide_many((0.0, 0.0), STRAIGHT, np.array(pedestrians)) == from_list
