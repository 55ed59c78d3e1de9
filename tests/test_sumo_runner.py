"""Real SUMO runs (libsumo): decisions drive speeds, baselines behave as they should, outputs hold."""

import csv
import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from chicken_traffic.errors import ChickenInputError
from chicken_traffic.sumo.metrics import Recorder
from chicken_traffic.sumo.runner import PHASES, simulate
from chicken_traffic.sumo.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
SUMMARY_KEYS = ["policy", "pedestrian_policy", "seed", "sim_seconds", "wall_seconds", "vehicles_completed",
                "pedestrians_completed", "vehicle_mean_delay_s", "pedestrian_mean_delay_s", "interactions", "games_played",
                "near_misses", "collisions"]
DECISION_KEYS = ["time_s", "interaction_id", "vehicle_id", "pedestrian_id", "vehicle_distance_m", "pedestrian_distance_m",
                 "vehicle_boxes", "pedestrian_boxes", "interesting", "vehicle_yield_prob", "pedestrian_yield_prob",
                 "vehicle_action", "pedestrian_action"]
# One car, one person per minute on the crosswalk, timed to meet at the crossing.
TRIAL = """net = "crosswalk"
safety = "{safety}"
duration_s = 40
lookahead_s = 20
pass_time_s = "bodies"
[vehicles]
routes = [["WC", "CE"]]
per_hour = 60
arrivals = "regular"
speed_mps = {speed}
start_distance_m = {start}
[pedestrians]
routes = [["SC", "CN"]]
paired = true
start_distance_m = [10.0, 10.0]
start_delay_s = [{delay}, {delay}]
[boxes]
vehicle_m = {box}
"""


def rows(path):
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


def steps(decisions):
    """Consecutive decision rows of the same interaction: (row, next row half a second later)."""
    by_interaction = {}
    for row in decisions:
        by_interaction.setdefault(row["interaction_id"], []).append(row)
    return [(a, b) for group in by_interaction.values() for a, b in zip(group, group[1:])
            if abs(float(b["time_s"]) - float(a["time_s"]) - 0.5) < 1e-9]


def trial(tmp_path, speed, start, delay, box, safety="none"):
    """One car and one person timed to meet; the paper's pure model unless ``safety`` says otherwise."""
    path = tmp_path / f"trial-{speed}-{delay}-{safety}.toml"
    path.write_text(TRIAL.format(speed=speed, start=start, delay=delay, box=box, safety=safety))
    return load_scenario(path)


@pytest.fixture(scope="module")
def pod_runs(tmp_path_factory, openpodcar_chicken_run):
    out = tmp_path_factory.mktemp("pod") / "assertive"
    # chicken pedestrians: the 120 trials the fit reads too (conftest.py), as they (with the fitted 3 s) rarely yield
    # and their SLOW steps need a sample (at 40 trials 3, too few); the pod facing assertive ones takes 11 SLOW steps
    # in the first 20 trials, each one checked
    scenario = load_scenario(SCENARIOS / "openpodcar.toml").with_overrides(duration_s=1200.0, safety="none")
    chicken = json.loads((openpodcar_chicken_run / "summary.json").read_text())
    return {"assertive": (simulate(scenario, "chicken", "assertive", out, progress=False), out),
            "chicken": (chicken, openpodcar_chicken_run)}


def test_pod_keeps_its_speed_on_fast_and_halves_it_on_slow(pod_runs):
    summary, out = pod_runs["assertive"]
    transitions = steps(rows(out / "decisions.csv"))
    seen = set()
    for before, after in transitions:
        expected = 0.2 if before["vehicle_action"] == "FAST" else 0.1
        assert float(after["vehicle_speed_mps"]) == pytest.approx(expected, abs=1e-6)
        seen.add(before["vehicle_action"])
    assert seen == {"FAST", "SLOW"} and summary["games_played"] > 0


def test_chicken_pedestrians_walk_at_their_drawn_speed(pod_runs):
    _, out = pod_runs["chicken"]
    reached = {"FAST": [], "SLOW": []}
    for before, after in steps(rows(out / "decisions.csv")):
        if float(before["pedestrian_speed_mps"]) > 0:  # not the step it set off
            target = 0.4 if before["pedestrian_action"] == "FAST" else 0.2
            assert float(after["pedestrian_speed_mps"]) <= target + 1e-6  # the command is a cap
            reached[before["pedestrian_action"]].append(float(after["pedestrian_speed_mps"]) == pytest.approx(target))
    # SUMO's pedestrian model still stops people in front of a vehicle's body: the cap is reached
    # in most steps, not all
    assert all(len(hits) > 3 and sum(hits) >= 0.8 * len(hits) for hits in reached.values())


def test_urban_speed_follows_the_decision_within_the_cars_limits(tmp_path):
    scenario = trial(tmp_path, 13.89, 0.0, 10.0, 6.945)
    simulate(scenario, "chicken", "assertive", tmp_path / "out", progress=False)
    transitions = steps(rows(tmp_path / "out" / "decisions.csv"))
    actions = set()
    for before, after in transitions:
        speed, command = float(before["vehicle_speed_mps"]), float(before["vehicle_command_mps"])
        assert command == pytest.approx(13.89 if before["vehicle_action"] == "FAST" else 13.89 / 2)
        reachable = min(max(command, speed - 4.5 * 0.5), speed + 2.6 * 0.5)  # decel 4.5, accel 2.6 m/s^2
        assert float(after["vehicle_speed_mps"]) == pytest.approx(reachable, abs=1e-3)
        actions.add(before["vehicle_action"])
    assert actions == {"FAST", "SLOW"}


def test_sumo_default_brakes_for_the_pedestrian_where_chicken_holds_its_speed(tmp_path):
    # the person steps onto the zebra as the car arrives (SUMO measured: with a delay of 4 s or less
    # its own vehicle only slows, the person is across before the car is there)
    scenario = trial(tmp_path, 5.0, 60.0, 6.0, 2.5)
    interaction = {}
    for name, policy, safety in (("sumo", "sumo-default", "none"), ("pure", "chicken", "none"), ("safe", "chicken", "envelope")):
        simulate(scenario.with_overrides(safety=safety), policy, "assertive", tmp_path / name, progress=False)
        (interaction[name],) = rows(tmp_path / name / "interactions.csv")
    minimum = {name: float(row["vehicle_min_speed_mps"]) for name, row in interaction.items()}
    assert minimum["sumo"] < 0.3 * 5.0 and interaction["sumo"]["collision"] == "0"  # SUMO's pedestrian priority: stops
    # the pure game never goes below SLOW = half the desired speed, and here it runs the person down
    assert minimum["pure"] >= 0.5 * 5.0 - 1e-6 and interaction["pure"]["collision"] == "1"
    # beneath the same game, the envelope stops the car for the person on the zebra
    assert minimum["safe"] < 0.3 and interaction["safe"]["collision"] == "0" and interaction["safe"]["passed_first"] == "pedestrian"


@pytest.mark.parametrize("delay, stops", [(4.0, True), (10.0, False)])
def test_ttc_margin_stops_for_a_pedestrian_due_at_once_and_keeps_its_speed_before_a_late_one(tmp_path, delay, stops):
    # The car departs 60 m before the conflict at 5 m/s, the person 10 m from it `delay` s later.
    # delay 4: at the person's first step TTC = (40 - 3) / 5 = 7.4 s, TTV = 10 / 1.39 = 7.2 s: yield.
    # delay 10: TTC = (15.1 - 3) / 5 = 2.4 s, TTV = 7.2 s > 2.4 + 4.5 s, and the gap grows as the car
    # comes closer: it passes first at 5 m/s throughout (SUMO alone would brake for the person on its
    # priority zebra: the policy's decision governs). Half a second earlier (delay 9.5) the gap is 4.2 s.
    scenario = trial(tmp_path, 5.0, 60.0, delay, 2.5)
    simulate(scenario, "ttc-margin", "assertive", tmp_path / "out", progress=False)
    (interaction,) = rows(tmp_path / "out" / "interactions.csv")
    assert interaction["passed_first"] == ("pedestrian" if stops else "vehicle")
    decisions = rows(tmp_path / "out" / "decisions.csv")
    if stops:  # brakes to stop 1 m before the crossing, and goes on once the person is across (before standing)
        assert min(float(r["vehicle_command_mps"]) for r in decisions) < 5.0
        assert float(interaction["vehicle_min_speed_mps"]) < 0.3 * 5.0 and interaction["collision"] == "0"
    else:  # commanded 5 m/s at every step; driven at 5 m/s from the first command on (SUMO's own
        # junction model reacts to the person in the step it appears, before the first decision)
        assert {float(r["vehicle_command_mps"]) for r in decisions} == {5.0}
        assert {float(r["vehicle_speed_mps"]) for r in decisions[1:]} == {5.0}


@pytest.fixture(scope="module")
def crosswalk(tmp_path_factory):
    return load_scenario(SCENARIOS / "crosswalk.toml").with_overrides(duration_s=240.0)


def test_outputs_hold_the_contract_columns_and_summary_keys(crosswalk, tmp_path):
    summary = simulate(crosswalk, "chicken", "chicken", tmp_path, progress=False)
    assert set(SUMMARY_KEYS) <= set(summary) and summary["complete"] is True
    assert json.loads((tmp_path / "summary.json").read_text()) == summary
    decisions = rows(tmp_path / "decisions.csv")
    assert set(DECISION_KEYS) <= set(decisions[0]) and {r["vehicle_action"] for r in decisions} <= {"FAST", "SLOW"}
    interactions = rows(tmp_path / "interactions.csv")
    assert len(interactions) == summary["interactions"] > 0
    assert sum(int(r["games_played"]) > 0 for r in interactions) == summary["games_played"]
    assert sum(int(r["near_miss"]) for r in interactions) == summary["near_misses"]
    agents = rows(tmp_path / "agents.csv")
    assert sum(int(a["completed"]) for a in agents if a["kind"] == "vehicle") == summary["vehicles_completed"] > 0
    assert sum(int(a["completed"]) for a in agents if a["kind"] == "pedestrian") == summary["pedestrians_completed"] > 0
    assert all(float(a["delay_s"]) >= 0 for a in agents)


def test_the_same_seed_gives_the_same_run(crosswalk, tmp_path):
    for name, seed in (("a", 0), ("b", 0), ("c", 1)):
        simulate(crosswalk.with_overrides(seed=seed), "chicken", "chicken", tmp_path / name, progress=False)
    text = lambda name: (tmp_path / name / "decisions.csv").read_text()
    assert text("a") == text("b") != text("c")


def test_traci_drives_the_same_run_as_libsumo(crosswalk, tmp_path):
    short = crosswalk.with_overrides(duration_s=120.0)
    summaries = {interface: simulate(short, "chicken", "chicken", tmp_path / interface, progress=False,
                                     traci=interface == "traci") for interface in ("libsumo", "traci")}
    assert summaries["traci"]["interface"] == "traci"
    assert (tmp_path / "libsumo" / "decisions.csv").read_text() == (tmp_path / "traci" / "decisions.csv").read_text()


def test_collisions_come_from_sumo_and_from_geometry(crosswalk, tmp_path):
    summary = simulate(crosswalk, "never-yield", "assertive", tmp_path, progress=False)
    interactions = rows(tmp_path / "interactions.csv")
    reported = {(c.split('collider="')[1].split('"')[0], c.split('victim="')[1].split('"')[0])
                for c in (tmp_path / "collisions.xml").read_text().split("<collision ")[1:]}
    flagged = {(r["vehicle_id"], r["pedestrian_id"]) for r in interactions if r["collision_sumo"] == "1"}
    assert summary["collisions_sumo"] > 0 and flagged <= reported
    assert all(float(r["min_separation_m"]) < 0.5 for r in interactions if r["collision_sumo"] == "1")
    assert summary["collisions"] >= max(summary["collisions_sumo"], summary["collisions_geometric"])


def test_always_yield_freezes_as_pedestrian_demand_grows(crosswalk, tmp_path):
    delay = {}
    for policy, safety in (("always-yield", "none"), ("chicken", "none"), ("chicken", "envelope")):
        for demand in (100.0, 600.0):
            variant = crosswalk.with_overrides(safety=safety, **{"pedestrians.per_hour": demand})
            out = tmp_path / f"{policy}-{safety}-{demand}"
            delay[policy, safety, demand] = simulate(variant, policy, "assertive", out, progress=False,
                                                     decisions=False)["vehicle_mean_delay_s"]
    assert delay["always-yield", "none", 600.0] > 2 * delay["always-yield", "none", 100.0]
    assert delay["always-yield", "none", 600.0] > 3 * delay["chicken", "none", 600.0]  # the pure game hardly waits
    # beneath the envelope chicken waits where it could not stop otherwise, and still less than always-yield
    assert delay["chicken", "none", 600.0] < delay["chicken", "envelope", 600.0] < delay["always-yield", "none", 600.0]


def test_a_sumo_error_is_one_clear_error(tmp_path):
    from chicken_traffic.sumo.nets import resolve_net

    broken = tmp_path / "broken.net.xml"
    text = resolve_net("crosswalk").read_text()
    broken.write_text(text.replace('<connection from="WC" to="CE" fromLane="0"', '<connection from="WC" to="CE" tl="nosuchlight" linkIndex="0" fromLane="0"'))
    scenario = load_scenario(SCENARIOS / "crosswalk.toml").with_overrides(net=str(broken))
    with pytest.raises(ChickenInputError, match="SUMO could not start the scenario: Error: The tls 'nosuchlight' is not known"):
        simulate(scenario, "chicken", "chicken", tmp_path / "out", progress=False)


def test_the_city_grid_runs_with_random_trips(tmp_path):
    scenario = load_scenario(SCENARIOS / "grid.toml").with_overrides(duration_s=90.0)
    summary = simulate(scenario, "chicken", "chicken", tmp_path, progress=False)
    assert summary["complete"] and summary["peak_agents"] > 100
    # a second count, from SUMO's tripinfo: agents departed and not arrived at each whole second (people
    # SUMO has loaded ahead of their departure are not in it, as they are in person.getIDCount)
    root = ET.parse(tmp_path / "tripinfo.xml").getroot()
    spans = [(float(t.get("depart")), float(t.get("arrival"))) for t in root.iter("tripinfo")]
    last_walk = lambda person: (person.findall("walk") or [ET.Element("walk", arrival="-1")])[-1]  # none yet: still walking
    spans += [(float(p.get("depart")), float(last_walk(p).get("arrival", "-1"))) for p in root.iter("personinfo")]
    present = [sum(depart <= second and not 0 <= arrival <= second for depart, arrival in spans) for second in range(1, 91)]
    assert summary["mean_agents"] == pytest.approx(np.mean(present), rel=0.03)
    assert summary["peak_agents"] == pytest.approx(max(present), rel=0.03)
    interactions = rows(tmp_path / "interactions.csv")
    assert summary["interactions"] == len(interactions) > 0
    assert len({r["crossing_id"] for r in interactions}) > 5  # games all over the city, not at one crossing
    # where the wall time went: every phase measured, and together they are the loop's own clock (rounded to ms each)
    phases = [summary[f"wall_seconds_{phase}"] for phase in PHASES]
    assert all(seconds > 0 for seconds in phases) and sum(phases) == pytest.approx(summary["wall_seconds"], abs=len(PHASES) * 5e-4)


def test_recorder_rows_are_reused_fresh_and_closed_rows_hold_what_was_recorded(tmp_path):
    recorder = Recorder(tmp_path, decisions=False)
    first = recorder.rows([("v1", "p1", "c"), ("v2", "p1", "c")], 1.0, np.array([True, False]))
    recorder.columns["min_separation_m"][first] = [0.4, 2.0]
    recorder.columns["collision_sumo"][first[0]] = True
    recorder.close([("v1", "p1", "c")], 3.5)
    again = recorder.rows([("v3", "p2", "c"), ("v2", "p1", "c")], 4.0, np.array([False, False]))
    assert again[0] == first[0] and again[1] == first[1]  # the closed row is reused, the open one kept
    assert recorder.columns["min_separation_m"][again[0]] == np.inf and not recorder.columns["collision_sumo"][again[0]]
    assert recorder.columns["interaction_id"][again].tolist() == [2, 1]
    recorder.close_all(5.0)
    recorder.shutdown()
    with open(tmp_path / "interactions.csv") as handle:
        rows = {row["vehicle_id"]: row for row in csv.DictReader(handle)}
    assert rows["v1"]["min_separation_m"] == "0.4" and rows["v1"]["collision"] == "1" and rows["v1"]["end_time_s"] == "3.5"
    # no decision recorded: at fault (the person kept to the assumption), first decision's numbers blank
    assert rows["v1"]["collision_vehicle_at_fault"] == "1" and rows["v1"]["vehicle_boxes"] == "" and rows["v1"]["vehicle_controlled"] == "1"
    assert rows["v3"]["min_separation_m"] == "inf" and rows["v3"]["start_time_s"] == "4.0" and rows["v3"]["collision"] == "0"
    assert recorder.finished["interactions"] == 3 and recorder.finished["collisions_vehicle_at_fault"] == 1
