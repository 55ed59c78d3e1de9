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
    # in a walk SUMO gives timeLoss 0; p2's departure had not come (depart -1, no walk): not an agent yet.
    # Waiting: p0 stood 1 s, p1 70 s
    assert summary == {"vehicles_completed": 1, "vehicles_unfinished": 1, "vehicles_undeparted": 1,
                       "pedestrians_completed": 1, "pedestrians_unfinished": 1,
                       "vehicle_mean_delay_s": round((4.5 + 63 + 40) / 3, 3), "pedestrian_mean_delay_s": (2 + 70) / 2,
                       "pedestrian_mean_waiting_s": (1 + 70) / 2}
    with open(tmp_path / "agents.csv") as handle:
        agents = {row["agent_id"]: row for row in csv.DictReader(handle)}
    assert [agents[a]["state"] for a in ("v0", "v1", "v2", "p0", "p1")] == ["completed", "unfinished", "undeparted",
                                                                             "completed", "unfinished"]
    assert agents["v2"]["depart_s"] == "" and "p2" not in agents


# People of several walks (a person's attributes sum its walks'), one walk of p1 not ended (timeLoss 0 so far);
# a car that stood 30 s, whose waiting is not a person's
WALKS = """<tripinfos>
    <tripinfo id="v0" depart="0.00" departDelay="0.00" arrival="50.00" duration="50.00" timeLoss="35.00" waitingTime="30.00"/>
    <personinfo id="p0" depart="0.00" duration="60.00" waitingTime="2.00" timeLoss="5.00" traveltime="60.00">
        <walk depart="0.00" arrival="30.00" duration="30.00" timeLoss="2.00" waitingTime="1.50"/>
        <walk depart="30.00" arrival="60.00" duration="30.00" timeLoss="3.00" waitingTime="0.50"/>
    </personinfo>
    <personinfo id="p1" depart="5.00" duration="-1" waitingTime="8.25" timeLoss="4.00" traveltime="-1">
        <walk depart="5.00" arrival="40.00" duration="35.00" timeLoss="4.00" waitingTime="2.25"/>
        <walk depart="40.00" arrival="-1" duration="20.00" timeLoss="0.00" waitingTime="6.00"/>
    </personinfo>
    <personinfo id="p2" depart="58.00" duration="-1" waitingTime="0.00" timeLoss="0.00" traveltime="-1">
        <walk depart="58.00" arrival="-1" duration="2.00" timeLoss="0.00" waitingTime="0.00"/>
    </personinfo>
</tripinfos>
"""


def test_a_persons_waiting_is_every_walk_stood_still_ended_or_not(tmp_path):
    (tmp_path / "tripinfo.xml").write_text(WALKS)
    summary = agent_delays(tmp_path / "tripinfo.xml", tmp_path / "agents.csv")
    # waiting: p0 1.5 + 0.5 = 2, p1 2.25 + 6 (its walk on the way) = 8.25, p2 0; over people, not walks (2.05)
    # nor the car's 30 s: (2 + 8.25 + 0) / 3 = 3.41666... Delay: p0 2 + 3, p1 4 + 6 (its waiting so far), p2 0
    assert summary["pedestrian_mean_waiting_s"] == 3.417 and summary["pedestrian_mean_delay_s"] == 5.0
    with open(tmp_path / "agents.csv") as handle:
        reader = csv.DictReader(handle)
        agents = {row["agent_id"]: row for row in reader}
    assert reader.fieldnames == ["agent_id", "kind", "state", "completed", "depart_s", "duration_s", "delay_s", "waiting_s"]
    assert {a: (row["delay_s"], row["waiting_s"]) for a, row in agents.items()} == {
        "v0": ("35.0", ""), "p0": ("5.0", "2.0"), "p1": ("10.0", "8.25"), "p2": ("0.0", "0.0")}


def test_nobody_walking_has_no_waiting_time(tmp_path):
    (tmp_path / "tripinfo.xml").write_text('<tripinfos><tripinfo id="v0" depart="0.00" arrival="9.00" duration="9.00" '
                                           'timeLoss="1.00"/></tripinfos>')
    summary = agent_delays(tmp_path / "tripinfo.xml", tmp_path / "agents.csv")
    assert summary["pedestrian_mean_waiting_s"] is None and summary["pedestrian_mean_delay_s"] is None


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
    # time stood still is part of the time lost: the queue's waiting, at most each person's delay
    assert all(0 <= float(p["waiting_s"]) <= float(p["delay_s"]) for p in people)
    assert summary["pedestrian_mean_waiting_s"] == round(sum(float(p["waiting_s"]) for p in people) / len(people), 3) > 10
