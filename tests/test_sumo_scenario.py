"""Scenario files load, and bad ones fail with one error naming the key and what is allowed."""

import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from chicken_traffic.errors import ChickenInputError
from chicken_traffic.sumo import nets
from chicken_traffic.sumo.conflicts import build_conflict_map
from chicken_traffic.sumo.demand import write_routes
from chicken_traffic.sumo.scenario import default_config, load_scenario

SCENARIOS = sorted((Path(__file__).resolve().parents[1] / "scenarios").glob("*.toml"))


def write(tmp_path, text):
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_shipped_scenarios_load_with_the_papers_penalties(path):
    scenario = load_scenario(path)
    assert scenario["net"] in nets.NETS or (scenario["net"].startswith(nets.SUMO_PREFIX) and nets.resolve_net(scenario["net"]).is_file())
    assert scenario["step_length_s"] == 0.5
    assert (scenario["penalties"]["vehicle_s"], scenario["penalties"]["pedestrian_s"]) == (100.0, 3.0)


def test_defaults_fill_what_a_file_leaves_out(tmp_path):
    scenario = load_scenario(write(tmp_path, 'net = "grid"\n[vehicles]\ndemand = "random"\n[pedestrians]\ndemand = "random"\n'))
    assert scenario["duration_s"] == default_config()["duration_s"]
    assert scenario["boxes"] == default_config()["boxes"]


@pytest.mark.parametrize("text, message", [
    ("speed = 3\n", "unknown scenario setting(s) speed; allowed: name, net"),
    ("[vehicles]\ncolour = 'red'\n", "unknown scenario setting(s) vehicles.colour; allowed: vehicles.demand"),
    ("step_length_s = -1\n", "'step_length_s' must be a number in [0.001, 10]"),
    ("chicken_share = 1.5\n", "'chicken_share' must be a number in [0, 1]"),
    ("policy = 'polite'\n", "'policy' must be one of chicken, ttc-margin, sumo-default, always-yield, never-yield"),
    ("[ttc_margin]\nego_pass_first_margin_s = -1\n", "'ttc_margin.ego_pass_first_margin_s' must be a number in [0, 600]"),
    ("[ttc_margin]\nmin_vehicle_speed_mps = 0\n", "'ttc_margin.min_vehicle_speed_mps' must be a number in (0, 100]"),
    ("[ttc_margin]\nno_intention_distance_m = [5.0, 1.0]\n", "'ttc_margin.no_intention_distance_m' (ascending)"),
    ("[ttc_margin]\nno_intention_timeout_s = [1.0]\n", "must be lists of the same length, got [1.0, 5.0] and [1.0]"),
    ("[ttc_margin]\nno_intention_timeout_s = 'soon'\n", "'ttc_margin.no_intention_timeout_s' must be a non-empty list"),
    ("[pedestrians]\npolicy = 'shy'\n", "'pedestrians.policy' must be one of chicken, sumo-default, assertive"),
    ("[vehicles]\nroutes = ['WC']\n", "'vehicles.routes' must be a list of [from_edge, to_edge] pairs"),
    ("[penalties]\nvehicle_s = 0\n", "'penalties.vehicle_s' must be a number in (0"),
    ("decision_period_s = 0.75\n", "whole multiple"),
    ("seed = 1.5\n", "scenario setting 'seed' must be an integer in [0, 2147483647], got 1.5"),
    ("seed = 2147483648\n", "'seed' must be an integer in [0, 2147483647]"),
    ("duration_s = 0.1\n", "'duration_s' must be a whole number of steps of step_length_s = 0.5 s (at least one), got 0.1"),
    ("duration_s = 60.25\n", "'duration_s' must be a whole number of steps of step_length_s = 0.5 s"),
    ("vehicles = 3\n", "scenario setting 'vehicles' must be a mapping of settings, got 3"),
    ("pass_time_s = 'soon'\n", "scenario setting 'pass_time_s' must be a number in (0, 1e+13] s or None or 'boxes' or 'bodies', got 'soon'"),
    ("duration_s = = 3\n", "not valid TOML"),
])
def test_bad_values_name_the_key_and_what_is_allowed(tmp_path, text, message):
    with pytest.raises(ChickenInputError, match=None) as error:
        load_scenario(write(tmp_path, 'net = "crosswalk"\n' + text if not text.startswith("duration_s = =") else text))
    assert message in str(error.value)


@pytest.mark.parametrize("changes", [{"duration_s": 0.5}, {"seed": 2147483647}, {"seed": 0},
                                     {"step_length_s": 0.1, "decision_period_s": 0.1, "duration_s": 0.3}])
def test_the_edges_of_the_allowed_durations_and_seeds_load(changes):
    # one step; SUMO's largest seed; 0.3 s of 0.1 s steps, which floats make 2.9999999999999996
    crosswalk = load_scenario(Path(__file__).resolve().parents[1] / "scenarios" / "crosswalk.toml")
    assert {key: crosswalk.with_overrides(**changes)[key] for key in changes} == changes


def test_missing_scenario_file(tmp_path):
    with pytest.raises(ChickenInputError, match="does not exist"):
        load_scenario(tmp_path / "nope.toml")


def test_a_person_who_never_reaches_a_crossing_is_refused(tmp_path):
    scenario = load_scenario(write(tmp_path, 'net = "crosswalk"\n[vehicles]\nroutes = [["WC", "CE"]]\n'
                                             '[pedestrians]\nroutes = [["SC", "SC"]]\n'))
    conflicts = build_conflict_map(nets.resolve_net("crosswalk"))
    with pytest.raises(ChickenInputError, match="SC -> SC never reaches a crossing"):
        write_routes(scenario, conflicts, tmp_path / "r.rou.xml", pedestrian_ignores_vehicles=False)
    scenario = scenario.with_overrides(**{"pedestrians.routes": [["SC", "WC"]]})
    with pytest.raises(ChickenInputError, match="edge 'WC' is not in the net or does not allow pedestrians"):
        write_routes(scenario, conflicts, tmp_path / "r.rou.xml", pedestrian_ignores_vehicles=False)


def test_demand_is_drawn_from_the_seed_alone(tmp_path):
    scenario = load_scenario(SCENARIOS[[p.stem for p in SCENARIOS].index("crosswalk")])
    conflicts = build_conflict_map(nets.resolve_net("crosswalk"))
    texts = []
    for name, ignores in (("a", False), ("b", True), ("c", False)):
        write_routes(scenario.with_overrides(seed=0 if name != "c" else 1), conflicts, tmp_path / f"{name}.xml", ignores)
        texts.append([line for line in (tmp_path / f"{name}.xml").read_text().splitlines() if "<vType" not in line])
    assert texts[0] == texts[1]  # the pedestrian policy changes the walkers' type, not the traffic
    assert texts[0] != texts[2]


def test_a_route_file_lists_every_agent_once_in_departure_order(tmp_path):
    """The streamed writer: ids numbered in departure order, cars before people at the same time, the
    policy's cars the ones returned, each person starting at the far end of its own route's sidewalk."""
    scenario = load_scenario(SCENARIOS[[p.stem for p in SCENARIOS].index("crosswalk")]).with_overrides(
        duration_s=3600.0, chicken_share=0.5, **{"pedestrians.per_hour": 3000.0, "vehicles.arrivals": "regular",
                                                 "pedestrians.arrivals": "regular"})
    conflicts = build_conflict_map(nets.resolve_net("crosswalk"))
    controlled = write_routes(scenario, conflicts, tmp_path / "r.xml", pedestrian_ignores_vehicles=False)
    agents = [e for e in ET.parse(tmp_path / "r.xml").getroot() if e.tag != "vType"]
    # regular arrivals: 300 cars and 3,000 people an hour on each of two routes, every 12 s and 1.2 s from 0
    assert (sum(e.tag == "trip" for e in agents), sum(e.tag == "person" for e in agents)) == (600, 6000)
    assert [e.get("id")[1:] for e in agents] == [str(i) for i in range(len(agents))]
    assert [(float(e.get("depart")), e.tag == "person") for e in agents] == sorted((float(e.get("depart")), e.tag == "person")
                                                                                for e in agents)
    assert controlled == {e.get("id") for e in agents if e.get("type") == "controlled"} and 200 < len(controlled) < 400
    starts = {(e[0].get("from"), e.get("departPos"), e[0].get("arrivalPos")) for e in agents if e.tag == "person"}
    # the 25.3 m sidewalks walked end to end: SC runs from its far end (0) to the crossing, CN from the crossing to 25.3
    assert starts == {("SC", "0.00", "25.30"), ("CN", "25.30", "0.00")}
