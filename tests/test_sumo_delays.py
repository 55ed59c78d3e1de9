"""Delays count every agent whose departure came: arrived, on its way, or (a vehicle) still waiting to enter."""

import csv
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from chicken_traffic.sumo.metrics import agent_delays
from chicken_traffic.sumo.runner import simulate
from chicken_traffic.sumo.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"

# What SUMO 1.28 writes at --end 100 with write-unfinished and write-undeparted (attributes trimmed)
TRIPINFO = """<tripinfos>
    <tripinfo id="v0" depart="2.00" departDelay="0.50" arrival="30.00" duration="28.00" timeLoss="4.00"/>
    <tripinfo id="v1" depart="10.00" departDelay="3.00" arrival="-1.00" duration="90.00" timeLoss="60.00"/>
    <tripinfo id="v2" depart="-1" departDelay="40.00" arrival="-1.00" duration="0.00" timeLoss="0.00"/>
    <personinfo id="p0" depart="1.00" duration="50.00" waitingTime="1.00" timeLoss="2.00" traveltime="50.00">
        <walk depart="1.00" arrival="51.00" duration="50.00" timeLoss="2.00" waitingTime="1.00"/>
    </personinfo>
    <personinfo id="p1" depart="20.00" duration="-1" waitingTime="70.00" timeLoss="0.00" traveltime="-1">
        <walk depart="20.00" arrival="-1" duration="80.00" timeLoss="0.00" waitingTime="70.00"/>
    </personinfo>
    <personinfo id="p2" depart="-1" duration="0.00" waitingTime="0.00" timeLoss="0.00" traveltime="0.00"/>
</tripinfos>
"""


def test_unfinished_and_undeparted_agents_count_with_their_delay_so_far(tmp_path):
    (tmp_path / "tripinfo.xml").write_text(TRIPINFO)
    summary = agent_delays(tmp_path / "tripinfo.xml", tmp_path / "agents.csv")
    # vehicles: 4 + 0.5 arrived; 60 + 3 on its way; 40 waiting to enter. People: 2 arrived; 70 standing
    # in a walk SUMO gives timeLoss 0; p2's departure had not come (depart -1, no walk): not an agent yet
    assert summary == {"vehicles_completed": 1, "vehicles_unfinished": 1, "vehicles_undeparted": 1,
                       "pedestrians_completed": 1, "pedestrians_unfinished": 1,
                       "vehicle_mean_delay_s": round((4.5 + 63 + 40) / 3, 3), "pedestrian_mean_delay_s": (2 + 70) / 2}
    with open(tmp_path / "agents.csv") as handle:
        agents = {row["agent_id"]: row for row in csv.DictReader(handle)}
    assert [agents[a]["state"] for a in ("v0", "v1", "v2", "p0", "p1")] == ["completed", "unfinished", "undeparted",
                                                                             "completed", "unfinished"]
    assert agents["v2"]["depart_s"] == "" and "p2" not in agents


@pytest.fixture(scope="module")
def overloaded(tmp_path_factory):
    """60 s of the crosswalk at 3,000 cars and 20,000 people an hour each way: queues both sides."""
    scenario = load_scenario(SCENARIOS / "crosswalk.toml").with_overrides(
        duration_s=60.0, **{"vehicles.per_hour": 3000.0, "pedestrians.per_hour": 20000.0})
    out = tmp_path_factory.mktemp("overloaded")
    return simulate(scenario, "chicken", "chicken", out, progress=False, decisions=False), out


def test_an_overloaded_crossing_counts_the_queues(overloaded):
    summary, out = overloaded
    with open(out / "agents.csv") as handle:
        agents = list(csv.DictReader(handle))
    wanted = {e.get("id"): float(e.get("depart")) for e in ET.parse(out / "routes.rou.xml").getroot() if e.get("depart")}
    vehicles = [a for a in agents if a["kind"] == "vehicle"]
    # every car due within the run is counted once (the routes file says which), however far it got
    assert sorted(a["agent_id"] for a in vehicles) == sorted(k for k, t in wanted.items() if k[0] == "v" and t <= 60.0)
    undeparted = [a for a in vehicles if a["state"] == "undeparted"]
    assert summary["vehicles_undeparted"] == len(undeparted) > 10 and summary["pedestrians_unfinished"] > 100
    for car in undeparted:  # waiting to enter since its departure time: the rest of the run
        assert float(car["delay_s"]) == pytest.approx(60.0 - wanted[car["agent_id"]], abs=0.01)
    people = [a for a in agents if a["kind"] == "pedestrian"]
    assert all(0 <= float(p["delay_s"]) <= 60.0 - wanted[p["agent_id"]] + 0.5 for p in people)  # never more than its time out
    mean = lambda rows: round(sum(float(r["delay_s"]) for r in rows) / len(rows), 3)
    assert (summary["vehicle_mean_delay_s"], summary["pedestrian_mean_delay_s"]) == (mean(vehicles), mean(people))
    assert summary["pedestrian_mean_delay_s"] > 10  # people stood in the queue (SUMO's timeLoss alone: 0.24 s a person)
