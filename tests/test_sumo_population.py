"""A population in SUMO: every agent draws its own penalty once and plays its own symmetric game."""

import csv

import pytest

from chicken_traffic import solve
from chicken_traffic.errors import ChickenInputError
from chicken_traffic.penalties import draw_penalty
from chicken_traffic.sumo.runner import simulate
from chicken_traffic.sumo.scenario import load_scenario

POPULATION = """net = "crosswalk"
duration_s = 300
seed = 4
[vehicles]
routes = [["WC", "CE"], ["EC", "CW"]]
[pedestrians]
routes = [["SC", "CN"], ["CN", "SC"]]
per_hour = 400
[penalties]
pedestrian_s = { distribution = "lognormal", median = 3.0, sigma = 0.8 }
vehicle_s = { distribution = "choice", values = [3, 100], weights = [0.7, 0.3] }
"""


def rows(path):
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


@pytest.fixture(scope="module")
def population(tmp_path_factory):
    folder = tmp_path_factory.mktemp("population")
    (folder / "population.toml").write_text(POPULATION)
    scenario = load_scenario(folder / "population.toml")
    simulate(scenario, "chicken", "chicken", folder / "out", progress=False)
    return scenario, folder / "out"


def test_each_agent_plays_the_symmetric_game_of_its_own_draw(population):
    scenario, out = population
    penalties = scenario["penalties"]
    decisions = rows(out / "decisions.csv")
    games = [r for r in decisions if r["interesting"] == "1"]
    assert len(games) > 30
    for row in games:
        # the expected penalty drawn again here, then its game solved on its own
        vehicle_u = draw_penalty(penalties["vehicle_s"], 4, "vehicle", row["vehicle_id"])
        pedestrian_u = draw_penalty(penalties["pedestrian_s"], 4, "pedestrian", row["pedestrian_id"])
        assert float(row["vehicle_u_crash"]) == pytest.approx(vehicle_u, abs=5e-5)
        assert float(row["pedestrian_u_crash"]) == pytest.approx(pedestrian_u, abs=5e-5)
        n = int(row["game_boxes"])
        assert float(row["vehicle_yield_prob"]) == pytest.approx(solve(vehicle_u, n + 1).yield_prob[n, n, 1], abs=5e-5)
        assert float(row["pedestrian_yield_prob"]) == pytest.approx(solve(pedestrian_u, n + 1).yield_prob[n, n, 0], abs=5e-5)
    drawn = {r["pedestrian_id"]: r["pedestrian_u_crash"] for r in decisions}
    assert len(set(drawn.values())) == len(drawn) > 20  # a lognormal: every person its own
    assert {float(r["vehicle_u_crash"]) for r in decisions} == {3.0, 100.0}


def test_interactions_record_both_penalties(population):
    _, out = population
    decisions = {(r["vehicle_id"], r["pedestrian_id"]): (r["vehicle_u_crash"], r["pedestrian_u_crash"]) for r in rows(out / "decisions.csv")}
    interactions = rows(out / "interactions.csv")
    for row in interactions:
        key = (row["vehicle_id"], row["pedestrian_id"])
        if key in decisions:
            assert tuple(float(v) for v in decisions[key]) == pytest.approx((float(row["vehicle_u_crash"]), float(row["pedestrian_u_crash"])), abs=1e-4)


def test_a_distribution_needs_own_beliefs(tmp_path):
    path = tmp_path / "shared.toml"
    path.write_text(POPULATION.replace("[penalties]", '[penalties]\nbeliefs = "shared"'))
    with pytest.raises(ChickenInputError, match="penalties.vehicle_s' is a distribution, which needs penalties.beliefs = 'own'"):
        load_scenario(path)
