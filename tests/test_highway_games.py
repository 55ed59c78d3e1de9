"""Who plays whom on the crosswalk: conflict distances, urgency and the two controllers' draws."""

import numpy as np
import pytest

from chicken_traffic import solve
from chicken_traffic.highway.games import GAME_FEATURES, CrosswalkGames, conflict_distances, game_state, most_urgent
from chicken_traffic.solver import X, Y

SETTINGS = {"vehicle_u_crash": 100.0, "pedestrian_u_crash": 3.0, "vehicle_fast_speed": 10.0, "pedestrian_fast_speed": 1.4,
            "vehicle_box": 5.0, "pedestrian_box": 0.7, "pass_time": 1.29}


def test_conflict_distances_along_lane_and_walk_nan_once_passed():
    vehicle_x = np.array([150.0, 210.0])  # the second is past the crosswalk
    lane_y = np.array([0.0, 4.0])
    pedestrians = np.array([[200.0, -3.0], [201.0, 6.0], [199.0, 2.0]])
    sign = np.array([1.0, -1.0, 1.0])  # the third walks +y and has passed lane 0 (y = 0)
    vehicle, pedestrian = conflict_distances(vehicle_x, lane_y, pedestrians, sign)
    np.testing.assert_allclose(vehicle[0], [50.0, 51.0, np.nan])
    np.testing.assert_allclose(pedestrian[0], [3.0, 6.0, np.nan])
    assert np.isnan(vehicle[1]).all() and np.isnan(pedestrian[1]).all()


def test_most_urgent_takes_fewest_boxes_then_closest_times():
    owner = np.array([0, 0, 0, 1, 1])
    candidates = np.array([True, True, True, False, False])
    game_boxes = np.array([5, 3, 3, 1, 1])
    gap = np.array([0.1, 0.9, 0.2, 0.0, 0.0])
    np.testing.assert_array_equal(most_urgent(owner, candidates, (gap, game_boxes), 3), [2, -1, -1])


def test_agents_without_an_interesting_conflict_go_fast():
    games = CrosswalkGames(seed=0, **SETTINGS)
    # vehicle 0 meets pedestrian 0 in a game (5 s both); pedestrian 1 is 10 s away, vehicle 1 has passed
    vehicle = np.array([[50.0, 50.0], [np.nan, np.nan]])
    pedestrian = np.array([[7.0, 14.0], [np.nan, np.nan]])
    outcomes = [games.play(vehicle, pedestrian, ego_index=1) for _ in range(200)]
    assert all(o.vehicle_multipliers[1] == 1.0 and o.pedestrian_multipliers[1] == 1.0 for o in outcomes)
    assert all(o.ego is None for o in outcomes)
    vehicle_slow = np.mean([o.vehicle_multipliers[0] == 0.5 for o in outcomes])
    pedestrian_slow = np.mean([o.pedestrian_multipliers[0] == 0.5 for o in outcomes])
    first = games.play(vehicle, pedestrian, ego_index=0).ego
    assert first.interesting and first.game_boxes == 10
    # each side draws from its own equilibrium yield probability (binomial, 200 draws: 4 sd)
    for rate, p in ((vehicle_slow, first.vehicle_yield_prob), (pedestrian_slow, first.pedestrian_yield_prob)):
        assert abs(rate - p) < 4 * np.sqrt(p * (1 - p) / 200) + 1e-9


def test_an_agent_in_two_games_goes_slow_if_either_draws_slow():
    """The core's one rule (safety.slowest_per_agent), not the most urgent game's draw alone."""
    games = CrosswalkGames(seed=0, **SETTINGS)
    # one pedestrian 7 m (10 boxes) out meets two vehicles, 50 m and 45 m out (10 and 9 boxes): games n = 10 and n = 9
    vehicle, pedestrian = np.array([[50.0], [45.0]]), np.array([[7.0], [7.0]])
    plays = 1000
    outcomes = [games.play(vehicle, pedestrian, ego_index=None) for _ in range(plays)]
    slow = np.mean([o.pedestrian_multipliers[0] == 0.5 for o in outcomes])
    p10, p9 = (solve(3.0, size=n + 1).yield_prob[n, n, Y] for n in (10, 9))  # the pedestrian's own game, 3 s
    either = 1 - (1 - p10) * (1 - p9)  # two independent draws: 0.21; the most urgent (n = 9) alone: 0.13
    assert abs(slow - either) < 4 * np.sqrt(either * (1 - either) / plays)
    # each vehicle plays one game: its own draw, at its own yield probability (100 s)
    for index, n in ((0, 10), (1, 9)):
        p = solve(100.0, size=n + 1).yield_prob[n, n, X]
        rate = np.mean([o.vehicle_multipliers[index] == 0.5 for o in outcomes])
        assert abs(rate - p) < 4 * np.sqrt(p * (1 - p) / plays)


def test_the_ego_sees_its_closest_conflict_even_without_a_game():
    games = CrosswalkGames(seed=0, **SETTINGS)
    vehicle = np.array([[50.0, 50.0]])
    pedestrian = np.array([[28.0, 14.0]])  # 20 s and 10 s against the vehicle's 5 s
    outcome = games.play(vehicle, pedestrian, ego_index=0)
    assert not outcome.ego.interesting and outcome.ego.pedestrian_boxes == 20  # 14 m / 0.7 m
    state = game_state(outcome.ego, max_boxes=2000)
    assert dict(zip(GAME_FEATURES, state, strict=True)) == pytest.approx(
        {"conflict": 1, "interesting": 0, "vehicle_boxes": 10, "pedestrian_boxes": 20, "game_boxes": 0, "vehicle_yield_prob": 0, "pedestrian_yield_prob": 0})
    assert not game_state(None, 2000).any()


def test_same_seed_same_draws():
    vehicle = np.array([[40.0, 45.0, 60.0]])
    pedestrian = np.array([[5.6, 6.3, 8.4]])
    def draws(seed):
        games = CrosswalkGames(seed=seed, **SETTINGS)
        return [games.play(vehicle, pedestrian, 0).pedestrian_multipliers.tolist() for _ in range(20)]

    assert draws(1) == draws(1) != draws(2)


def test_no_agents_no_games():
    outcome = CrosswalkGames(seed=0, **SETTINGS).play(np.zeros((2, 0)), np.zeros((2, 0)), ego_index=0)
    assert outcome.vehicle_multipliers.tolist() == [1.0, 1.0] and outcome.pedestrian_multipliers.size == 0 and outcome.ego is None
