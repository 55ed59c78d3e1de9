"""Penalty distributions: what is accepted, and what agents draw (checked against the distribution's
own statistics over many agents)."""

import math

import numpy as np
import pytest

from chicken_traffic import ChickenController, ChickenInputError, solve
from chicken_traffic.penalties import draw_penalty, parse_penalty, typical

LOGNORMAL = {"distribution": "lognormal", "median": 3.0, "sigma": 0.8}
CHOICE = {"distribution": "choice", "values": [3, 100], "weights": [0.7, 0.3]}


def test_a_number_is_everybody_s_penalty():
    assert parse_penalty("k", 3) == 3.0
    assert draw_penalty(3.0, 0, "pedestrian", "p1") == 3.0 == typical(3.0)


def test_lognormal_draws_have_the_median_and_log_spread_asked_for():
    spec = parse_penalty("k", LOGNORMAL)
    logs = np.log([draw_penalty(spec, 0, "pedestrian", f"p{i}") for i in range(4000)])
    # standard errors over 4,000 draws: 0.8 / sqrt(4000) = 0.013 for the mean of the log, 0.009 for its sd
    assert np.median(logs) == pytest.approx(math.log(3.0), abs=0.05)
    assert np.std(logs) == pytest.approx(0.8, abs=0.03)
    assert typical(spec) == 3.0
    assert draw_penalty(parse_penalty("k", {**LOGNORMAL, "sigma": 0}), 0, "pedestrian", "p1") == 3.0


def test_choice_draws_values_in_proportion_to_their_weights():
    spec = parse_penalty("k", CHOICE)
    drawn = [draw_penalty(spec, 1, "vehicle", f"v{i}") for i in range(4000)]
    assert set(drawn) == {3.0, 100.0}
    assert drawn.count(3.0) / 4000 == pytest.approx(0.7, abs=0.03)  # sd 0.007
    assert typical(spec) == 3.0
    equal = parse_penalty("k", {"distribution": "choice", "values": [1, 2]})
    assert equal["weights"] == [1.0, 1.0]


def test_an_agent_draws_once_whatever_the_order_and_agents_differ_by_seed_role_and_id():
    spec = parse_penalty("k", LOGNORMAL)
    first = [draw_penalty(spec, 5, "pedestrian", f"p{i}") for i in range(50)]
    backwards = [draw_penalty(spec, 5, "pedestrian", f"p{i}") for i in reversed(range(50))][::-1]
    assert first == backwards
    assert len(set(first)) == 50
    assert draw_penalty(spec, 6, "pedestrian", "p0") != first[0]
    assert draw_penalty(spec, 5, "vehicle", "p0") != first[0]


@pytest.mark.parametrize("value, named", [
    (0, r"k must be a number in \(0"), (-3, "k must be"), (math.inf, "k must be"), (True, "k must be"), ("3", "k must be"),
    ({"distribution": "normal"}, "distribution must be one of lognormal, choice"),
    ({"distribution": "lognormal", "median": 3}, "needs median and sigma"),
    ({"distribution": "lognormal", "median": 3, "sigma": -1}, r"sigma must be a number in \[0, 10\]"),
    ({"distribution": "lognormal", "median": 0, "sigma": 1}, "k: median must be"),
    ({"distribution": "lognormal", "median": 3, "sigma": 1, "mean": 2}, "unknown key.*mean"),
    ({"distribution": "choice", "values": []}, "non-empty list"),
    ({"distribution": "choice", "values": [3, -1]}, r"values\[1\] must be"),
    ({"distribution": "choice", "values": [3, 4], "weights": [1]}, "weights must be 2 numbers"),
    ({"distribution": "choice", "values": [3, 4], "weights": [0, 0]}, "positive sum"),
])
def test_bad_penalties_are_one_clear_error_naming_the_key(value, named):
    with pytest.raises(ChickenInputError, match=named):
        parse_penalty("k", value)


def test_per_pair_penalties_play_each_agent_s_own_symmetric_game():
    """Second method: one controller per penalty, and the solver's diagonal itself."""
    settings = dict(vehicle_fast_speed=1.0, pedestrian_fast_speed=1.0, vehicle_box=1.0, pedestrian_box=1.0, seed=0)
    vehicle_distance, pedestrian_distance = [3.5, 3.5, 5.5, 70.5, 9.0], [3.5, 3.4, 5.2, 70.3, 1.0]
    penalties = [3.0, 100.0, 3.0, 7.0, 100.0]
    mixed = ChickenController(u_crash=50.0, **settings).decide_distances(vehicle_distance, pedestrian_distance, u_crash=penalties)
    assert mixed.reason.tolist() == ["game", "game", "game", "game", "not-interesting"]
    for i, u in enumerate(penalties[:4]):
        alone = ChickenController(u_crash=u, **settings).decide_distances(vehicle_distance[i:i + 1], pedestrian_distance[i:i + 1])
        n = alone.game_boxes[0]
        assert mixed.game_boxes[i] == n
        # both players of a symmetric game yield alike on the diagonal (to the last bit or so)
        assert mixed.vehicle_yield_prob[i] == pytest.approx(alone.vehicle_yield_prob[0], abs=1e-12)
        assert mixed.vehicle_yield_prob[i] == pytest.approx(solve(u, n + 1).yield_prob[n, n, 1], abs=1e-12)
        assert mixed.pedestrian_yield_prob[i] == pytest.approx(alone.pedestrian_yield_prob[0], abs=1e-12)
    assert math.isnan(mixed.vehicle_yield_prob[4])
    with pytest.raises(ChickenInputError, match="u_crash must be"):
        ChickenController(**settings).decide_distances([3.5], [3.5], u_crash=[0.0])
