"""The safety envelope in SUMO: pair geometry, fault attribution, emergency stops within the step, and
no contact in SUMO's own collision output where the pure game collides."""

import csv
import re
import sys
from pathlib import Path

import numpy as np
import pytest
import traci.constants as tc

from chicken_traffic.safety import breaks_assumption
from chicken_traffic.sumo import envelope
from chicken_traffic.sumo.conflicts import build_conflict_map
from chicken_traffic.sumo.metrics import judge_person, vehicle_at_fault
from chicken_traffic.sumo.nets import resolve_net
from chicken_traffic.sumo.pairing import PairFinder, Person, Vehicle
from chicken_traffic.sumo.runner import simulate
from chicken_traffic.sumo.scenario import load_scenario

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_sumo_runner import rows, steps, trial  # noqa: E402

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def test_a_person_on_the_zebra_is_placed_against_each_lane():
    """crosswalk: the crossing runs north from (1.5, -3.2) to (1.5, 3.2); the eastbound lane meets it
    at (1.5, -1.6), the westbound at (1.5, 1.6). A person at (2.0, -2.6) walking north at 1.3 m/s."""
    scenario = load_scenario(SCENARIOS / "crosswalk.toml")
    finder = PairFinder(build_conflict_map(resolve_net("crosswalk")), scenario)
    vehicle = {tc.VAR_LANE_ID: "WC_0", tc.VAR_LANEPOSITION: 240.0, tc.VAR_ROUTE_INDEX: 0, tc.VAR_SPEED: 10.0,
               tc.VAR_POSITION: (-10.0, -1.6), tc.VAR_ANGLE: 90.0, tc.VAR_ALLOWED_SPEED: 13.89}
    oncoming = {**vehicle, tc.VAR_LANE_ID: "EC_0", tc.VAR_POSITION: (13.0, 1.6), tc.VAR_ANGLE: 270.0}
    person = {tc.VAR_ROAD_ID: ":C_c0", tc.VAR_POSITION: (2.0, -2.6), tc.VAR_SPEED: 1.3, tc.VAR_ANGLE: 0.0, tc.VAR_NEXT_EDGE: ":C_w0"}
    pairs = finder.pairs({"east": vehicle, "west": oncoming}, {"p": person},
                         {"east": Vehicle(("WC", "CE"), True), "west": Vehicle(("EC", "CW"), True)}, {"p": Person(("SC", "CN"))})
    east, west = (list(pairs["vehicle"]).index(v) for v in ("east", "west"))
    # eastbound: 11.5 m to go; the person 1 m south of the lane's centre line, 0.5 m east of the conflict point
    assert pairs["vehicle_distance"][east] == pytest.approx(251.5 - 240.0)
    assert (pairs["person_across"][east], pairs["person_along"][east]) == pytest.approx((-1.0, 0.5))
    # westbound: 4.2 m south of that lane's centre line, and 0.5 m *behind* its conflict point
    assert (pairs["person_across"][west], pairs["person_along"][west]) == pytest.approx((-4.2, -0.5))
    assert pairs["person_walk"][east] == pytest.approx(1.3) and pairs["person_walk"][west] == pytest.approx(1.3)
    # band: 0.9 (half the car) + 0.24 (the person's radius) + 0.7 (margin) each side, within the
    # crossing, which ends at the road's edges 1.6 m beyond each lane's centre line
    low, high = envelope.band(pairs)  # resampled to a millimetre
    assert (low[east], high[east]) == pytest.approx((-1.6, 1.84), abs=2e-3)
    assert (low[west], high[west]) == pytest.approx((-1.84, 1.6), abs=2e-3)
    distance, clear = envelope.zone(pairs, scenario)  # the whole 4 m crossing plus the radius, then the car
    assert distance[east] == pytest.approx(11.5 - 2.24, abs=2e-3) and clear == pytest.approx(4.48 + 4.5, abs=4e-3)


def test_behind_a_stuck_leader_a_car_keeps_the_option_instead_of_clearing_first():
    """A car 30 m before the zebra at 13.89 m/s, a person 6.64 m short of the band (which begins where the
    crossing does, 3.2 m south of the road's centre): the car clears first in (27.76 + 8.98) / 13.89 =
    2.6 s, before the person can arrive (5.1 s at 1.3 m/s); behind a stuck leader that
    leaves no room beyond the zone it may not count on that, and keeps the option to stop instead
    (it can: 30 - 2.24 - 1 m ahead against 6.9 + 10.7 m to stop at 9 m/s^2 after half a second)."""
    scenario = load_scenario(SCENARIOS / "crosswalk.toml")
    finder = PairFinder(build_conflict_map(resolve_net("crosswalk")), scenario)
    car = {tc.VAR_LANE_ID: "WC_0", tc.VAR_LANEPOSITION: 251.5 - 30.0, tc.VAR_ROUTE_INDEX: 0, tc.VAR_SPEED: 13.89,
           tc.VAR_POSITION: (-28.5, -1.6), tc.VAR_ANGLE: 90.0, tc.VAR_ALLOWED_SPEED: 13.89}
    person = {tc.VAR_ROAD_ID: ":C_w1", tc.VAR_POSITION: (1.5, -9.84), tc.VAR_SPEED: 1.3, tc.VAR_ANGLE: 0.0,
              tc.VAR_NEXT_EDGE: ":C_c0"}
    pairs = finder.pairs({"car": car}, {"p": person}, {"car": Vehicle(("WC", "CE"), True)}, {"p": Person(("SC", "CN"))})
    command = pairs["vehicle_desired"]
    assert envelope.pair_envelope(pairs, command, scenario).state.tolist() == ["free"]
    assert envelope.pair_envelope(pairs, command, scenario, can_clear=np.array([False])).state.tolist() == ["keep-option"]


@pytest.mark.parametrize("step, broken", [
    ((0.0, 1.3, -0.65, 1.3), False),  # walking across at FAST
    ((0.0, 0.65, -0.65, 1.3), False),  # slowing to SLOW (half of FAST) in the band is allowed
    ((0.0, 0.55, -0.65, 1.3), True),  # slowing below it is not
    ((-3.0, 0.0, -3.0, 1.3), False),  # stopping before the band is
    ((-3.0, 1.5, -3.6, 1.3), True),  # faster than FAST
    ((1.5, 1.3, 2.0, -1.3), True),  # back into the band from past it
])
def test_what_breaks_the_walking_assumption(step, broken):
    across, walk, last_across, last_walk = step
    assert bool(breaks_assumption(across, walk, last_across, last_walk, -1.84, 1.84, 1.3, "walking")) is broken


def test_every_contact_in_sumos_output_is_counted_once(tmp_path):
    """The pure game collides: the summary's SUMO count equals the distinct (vehicle, person) pairs of
    SUMO's own collision output, each held by one interaction or counted as untracked."""
    base = load_scenario(SCENARIOS / "crosswalk.toml").with_overrides(duration_s=300.0, safety="none",
                                                                    **{"pedestrians.per_hour": 800.0})
    summary = simulate(base, "never-yield", "assertive", tmp_path, progress=False, decisions=False)
    text = (tmp_path / "collisions.xml").read_text()
    pairs = set(re.findall(r'type="crossing"[^>]*collider="([^"]+)" victim="([^"]+)"', text))
    interactions = rows(tmp_path / "interactions.csv")
    assert summary["collisions_sumo"] == len(pairs) > 5
    assert sum(int(r["collision_sumo"]) for r in interactions) + summary["collisions_untracked"] == len(pairs)
    assert {(r["vehicle_id"], r["pedestrian_id"]) for r in interactions if r["collision_sumo"] == "1"} <= pairs


def test_fault_is_the_vehicles_unless_the_person_broke_the_assumption_when_it_could_not_stop():
    yes, no = np.array([True]), np.array([False])
    assert vehicle_at_fault(yes, no, no) and vehicle_at_fault(yes, yes, yes)
    assert not vehicle_at_fault(yes, yes, no) and not vehicle_at_fault(no, no, no)
    # (broke, could_stop_then) after a step; arguments: broke, could_stop_then, breaking, walked_in, appeared, can_stop
    assert judge_person(no, no, yes, no, no, yes) == (True, True)  # broke while the vehicle could still stop
    assert judge_person(no, no, yes, no, no, no) == (True, False)
    assert judge_person(yes, no, yes, no, no, yes) == (True, False)  # only the first break counts
    assert judge_person(yes, yes, no, yes, no, yes) == (True, False)  # walked into a standing car: excused
    # a person SUMO inserts next to the crossing: not the vehicle's doing only if it could no longer stop
    assert judge_person(no, no, no, no, yes, no) == (True, False)
    assert judge_person(no, no, no, no, yes, yes) == (False, False)


def test_an_emergency_stop_brakes_at_emergency_decel_within_the_step_and_never_harder(tmp_path):
    # 13.89 m/s, 110 m out; the person steps on as the car arrives: the pure game runs it down
    scenario = trial(tmp_path, 13.89, 110.0, 1.0, 6.945)
    pure = simulate(scenario, "chicken", "assertive", tmp_path / "pure", progress=False)
    safe = simulate(scenario.with_overrides(safety="envelope"), "chicken", "assertive", tmp_path / "safe", progress=False)
    assert pure["collisions_sumo"] == 1 and pure["collisions_vehicle_at_fault"] == 1
    assert safe["collisions"] == 0 and safe["emergency_stops"] == 1 and safe["safety"] == "envelope"
    drops = [(a["envelope_state"], (float(a["vehicle_speed_mps"]) - float(b["vehicle_speed_mps"])) / 0.5)
             for a, b in steps(rows(tmp_path / "safe" / "decisions.csv"))]
    assert max(rate for _, rate in drops) == pytest.approx(9.0)  # emergencyDecel, reached within the step
    # a brake harder than the comfortable 4.5 m/s^2 only ever follows an emergency decision
    assert all(rate <= 4.5 + 1e-6 for state, rate in drops if state != "emergency")
    (interaction,) = rows(tmp_path / "safe" / "interactions.csv")
    assert interaction["emergency_stop"] == "1" and interaction["passed_first"] == "pedestrian"


def test_no_contact_in_sumos_collision_output_where_the_pure_game_collides(tmp_path):
    base = load_scenario(SCENARIOS / "crosswalk.toml").with_overrides(duration_s=300.0, **{"pedestrians.per_hour": 800.0})
    runs = {safety: simulate(base.with_overrides(safety=safety), "chicken", "assertive", tmp_path / safety, progress=False,
                             decisions=False) for safety in ("none", "envelope")}
    assert runs["none"]["collisions_sumo"] > 5  # the pure model at 800 pedestrians an hour
    assert runs["envelope"]["collisions_sumo"] == runs["envelope"]["collisions_geometric"] == 0
    assert "<collision " not in (tmp_path / "envelope" / "collisions.xml").read_text()
    with open(tmp_path / "envelope" / "interactions.csv", newline="") as handle:
        interactions = list(csv.DictReader(handle))
    assert min(float(r["min_separation_m"]) for r in interactions) > 0
    assert runs["envelope"]["emergency_stops"] == sum(int(r["emergency_stop"]) for r in interactions) > 0
    assert runs["envelope"]["envelope_brakes"] == sum(int(r["envelope_brake"]) for r in interactions) > 0


def test_mid_block_crossings_are_told_from_junctions_of_vehicle_streams():
    assert build_conflict_map(resolve_net("crosswalk")).mid_block == {"C"}  # two roads in: the zebra's street
    grid = build_conflict_map(resolve_net("grid"))
    assert "D3" not in grid.mid_block and grid.mid_block == {"A0", "A6", "G0", "G6"}  # only the corners


def test_on_a_mid_block_zebra_the_envelope_does_not_hand_the_car_back_to_sumos_yielding(tmp_path):
    # the person steps on 3 s after the car has passed: the car clears first at full speed, where SUMO's
    # own right of way (speed modes with bit 3) would brake it for the person heading for the zebra
    scenario = trial(tmp_path, 13.89, 110.0, 3.0, 6.945, safety="envelope")
    summary = simulate(scenario, "chicken", "assertive", tmp_path / "out", progress=False)
    (interaction,) = rows(tmp_path / "out" / "interactions.csv")
    assert interaction["passed_first"] == "vehicle" and summary["collisions"] == 0
    assert float(interaction["vehicle_min_speed_mps"]) > 12.0
    sumo = simulate(scenario, "sumo-default", "assertive", tmp_path / "sumo", progress=False)
    (yielded,) = rows(tmp_path / "sumo" / "interactions.csv")
    assert float(yielded["vehicle_min_speed_mps"]) < 12.0 and sumo["collisions"] == 0


def test_measured_extents_are_kept_for_the_next_run_and_measured_again_when_anything_changes(tmp_path, monkeypatch):
    from chicken_traffic.sumo import pairing

    monkeypatch.setattr(pairing, "EXTENTS_DIR", tmp_path)
    monkeypatch.setattr(pairing, "_EXTENTS_IN_MEMORY", {})
    scenario = load_scenario(SCENARIOS / "crosswalk.toml")
    first = PairFinder(build_conflict_map(resolve_net("crosswalk")), scenario)
    conflicts = [c for found in first.conflicts.approach.values() for c in found]
    measured = [first.extents(c) for c in conflicts]
    assert first._measured == len({c.geometry.name for c in conflicts}) > 0
    first.save_extents()
    (kept,) = tmp_path.glob("*.json")
    pairing._EXTENTS_IN_MEMORY.clear()  # as a new process: read from the file
    again = PairFinder(build_conflict_map(resolve_net("crosswalk")), scenario)
    assert [again.extents(c) for c in [c for found in again.conflicts.approach.values() for c in found]] == measured
    assert again._measured == 0
    wider = PairFinder(again.conflicts, scenario.with_overrides(**{"envelope.band_margin_m": 1.5}))
    assert wider._store != again._store and wider.extents(conflicts[0]) != measured[0]
    assert wider._measured == 1 and kept.exists()
