"""A city the way a user brings one: an OSM extract through netconvert (sumo_nets/city.osm with
sumo_nets/city.netccfg), random trips, run without edits."""

import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from chicken_traffic.sumo import nets
from chicken_traffic.sumo.conflicts import build_conflict_map
from chicken_traffic.sumo.demand import _edges
from chicken_traffic.sumo.runner import simulate
from chicken_traffic.sumo.scenario import load_scenario

sys.path.insert(0, str(Path(__file__).resolve().parent))
from walking import unforeseen_crossings  # noqa: E402

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


@pytest.fixture(scope="module")
def city(tmp_path_factory):
    net = nets.build_net("city", cache_dir=tmp_path_factory.mktemp("nets"))
    return net, build_conflict_map(net)


def test_the_osm_extract_builds_with_signals_a_zebra_and_crossings_on_curved_multi_lane_roads(city):
    net, _ = city
    root = ET.parse(net).getroot()
    kinds = {j.get("id"): j.get("type") for j in root.iter("junction") if not j.get("id").startswith(":")}
    assert kinds["3"] == "traffic_light" and kinds["20"] == "priority"  # the signals and the zebra node
    crossings = nets.crossings(net)
    assert {":20_c0", ":20_c1"} <= set(crossings) and sum(c.startswith(":3_") for c in crossings) == 4
    main_street = [e for e in root.iter("edge") if e.get("id", "").startswith("100#")]
    assert all(sum(1 for lane in e.iter("lane") if lane.get("allow") != "pedestrian") == 2 for e in main_street)  # two lanes
    curved = [e for e in main_street if len(e.find("lane").get("shape").split()) > 2]
    assert curved, "the main street bends"


def test_a_conflict_at_every_crossing_a_vehicle_route_meets(city):
    """From the net file itself: every crossing over a drivable edge has conflicts in the tables."""
    net, conflicts = city
    drivable = {e.getID() for e in conflicts.net.getEdges(withInternal=False) if e.allows("passenger")}
    expected = {c for c, crossed in nets.crossings(net).items() if drivable & set(crossed)}
    tabled = {c.crossing for table in (conflicts.approach, conflicts.internal, conflicts.exit) for found in table.values() for c in found}
    assert expected and tabled == expected


def test_random_trips_start_and_end_where_every_other_edge_can_be_reached(city):
    """The demand's edges form one strongly connected part: SUMO routes every pair of them."""
    _, conflicts = city
    edges = _edges(conflicts, "passenger")
    net = conflicts.net
    assert 0 < len(edges) < sum(1 for e in net.getEdges(withInternal=False) if e.allows("passenger"))  # dead ends left out
    rng = np.random.default_rng(0)
    for _ in range(40):
        start, end = rng.choice(edges, size=2, replace=False)
        path, _ = net.getShortestPath(net.getEdge(str(start)), net.getEdge(str(end)), vClass="passenger")
        assert path is not None, (start, end)


def test_every_crossing_sumo_walks_in_the_city_was_foreseen(city, tmp_path):
    net_path, conflicts = city
    walked, missed = unforeseen_crossings(net_path, conflicts, _edges(conflicts, "pedestrian"), 150, 600.0, tmp_path, seed=3)
    assert walked > 50
    assert missed == []


def test_the_city_scenario_runs_with_sumo_s_own_vehicles(tmp_path):
    scenario = load_scenario(SCENARIOS / "city.toml").with_overrides(seed=1)
    own = simulate(scenario, "sumo-default", "chicken", tmp_path / "own", progress=False, decisions=False)
    assert own["complete"] and own["vehicles_completed"] > 10 and own["pedestrians_completed"] > 30


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_chicken_cars_keep_their_lane_by_people_at_a_crossing_and_touch_no_one(tmp_path, seed):
    """Each seed had a contact at the vehicle's fault when a car changed lanes by a crossing, into the
    lane where a person still was: seed 1 by the signals (a change for speed or courtesy while the
    car was paired), seeds 0 and 2 at the zebra on the four-lane street, where a car setting off
    after its person had left its lane's band moved into the next lane on the junction's internal
    lanes (the person was no longer paired with it, so its lanes were SUMO's to change)."""
    scenario = load_scenario(SCENARIOS / "city.toml").with_overrides(seed=seed)
    chicken = simulate(scenario, "chicken", "chicken", tmp_path / "chicken", progress=False, decisions=False)
    assert chicken["complete"] and chicken["vehicles_completed"] > 10 and chicken["pedestrians_completed"] > 30
    assert chicken["games_played"] > 20
    assert chicken["collisions_vehicle_at_fault"] == 0
