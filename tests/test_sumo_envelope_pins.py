"""Pins of ``chicken_traffic.sumo.envelope.pair_envelope``: every scenario setting it hands the core envelope is the
one that acts, at hand-worked thresholds.

Pairs come from the real ``PairFinder`` on the crosswalk net (as SUMO's subscriptions would give them): the
eastbound car on ``WC_0`` meets the zebra's conflict point at lane position 251.5; its conflict zone begins 2.24 m
before that (half the 4 m wide crossing plus the person's 0.24 m radius; measured on the net: 2.2394) and clearing it
takes 8.98 m (the zone's 4.48 m plus the car's 4.5 m); the band on the crossing is [-1.6, 1.84) about the lane's centre line (y = -1.6).
The scenario's defaults: period and reaction 0.5 s, decel 4.5, emergency decel 9.0, accel 2.6 m/s^2, stop margin 1 m,
FAST walk 1.3 m/s. A car at ``v`` keeps the option while ``room - v * 0.5 >= v**2 / (2 * 9)`` with ``room = d - 1``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import traci.constants as tc

from chicken_traffic.sumo import envelope
from chicken_traffic.sumo.conflicts import build_conflict_map
from chicken_traffic.sumo.nets import resolve_net
from chicken_traffic.sumo.pairing import PairFinder, Person, Vehicle
from chicken_traffic.sumo.scenario import Scenario, load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
CONFLICT = 251.5
"""The eastbound lane's position of the zebra's conflict point."""
BEFORE = 2.24
"""m from the zone's near edge to the conflict point (measured: 2.2394)."""
FAST = 13.89


@pytest.fixture(scope="module")
def crosswalk() -> tuple[Scenario, PairFinder]:
    scenario = load_scenario(SCENARIOS / "crosswalk.toml")
    return scenario, PairFinder(build_conflict_map(resolve_net("crosswalk")), scenario)


def car(distance: float, speed: float) -> dict[int, Any]:
    """The eastbound car ``distance`` m before its conflict zone at ``speed``."""
    position = CONFLICT - BEFORE - distance
    return {tc.VAR_LANE_ID: "WC_0", tc.VAR_LANEPOSITION: position, tc.VAR_ROUTE_INDEX: 0, tc.VAR_SPEED: speed,
            tc.VAR_POSITION: (position - 250.0, -1.6), tc.VAR_ANGLE: 90.0, tc.VAR_ALLOWED_SPEED: FAST}


STANDING_IN_BAND = {tc.VAR_ROAD_ID: ":C_c0", tc.VAR_POSITION: (1.5, -1.6), tc.VAR_SPEED: 0.0, tc.VAR_ANGLE: 0.0, tc.VAR_NEXT_EDGE: ":C_w0"}
"""On the lane's centre line on the zebra, standing: inside the band, no credit for walking out."""
APPROACHING = {tc.VAR_ROAD_ID: ":C_w1", tc.VAR_POSITION: (1.5, -9.84), tc.VAR_SPEED: 1.3, tc.VAR_ANGLE: 0.0, tc.VAR_NEXT_EDGE: ":C_c0"}
"""On the south footway walking north at FAST: 8.24 m south of the lane, 6.64 m short of the band: 5.108 s to enter."""


def pairs_of(finder: PairFinder, distance: float, speed: float, person: dict[int, Any],
             walker: Person | None = None) -> dict[str, np.ndarray]:
    pairs = finder.pairs({"car": car(distance, speed)}, {"p": person}, {"car": Vehicle(("WC", "CE"), True)},
                         {"p": walker or Person(("SC", "CN"))})
    assert len(pairs["vehicle"]) == 1
    return pairs


def decide(pairs: dict[str, np.ndarray], command: float, scenario: Scenario, **kwargs: Any) -> tuple[str, float, bool]:
    decided = envelope.pair_envelope(pairs, np.array([command]), scenario, **kwargs)
    return str(decided.state[0]), float(decided.cap[0]), bool(decided.can_stop[0])


def test_the_pairs_are_where_the_docstring_says(crosswalk) -> None:
    """The geometry the thresholds below rest on: zone edge, clearing length, band edges against the person."""
    scenario, finder = crosswalk
    pairs = pairs_of(finder, 15.0, 10.0, STANDING_IN_BAND)
    distance, clear = envelope.zone(pairs, scenario)
    low, high = envelope.band(pairs)
    assert distance[0] == pytest.approx(15.0, abs=2e-3) and clear[0] == pytest.approx(8.98, abs=2e-3)
    assert (low[0] - pairs["person_across"][0], high[0] - pairs["person_across"][0]) == pytest.approx((-1.6, 1.84), abs=2e-3)


def test_a_reaction_time_in_seconds_replaces_the_period(crosswalk) -> None:
    """At 10 m/s, 15 m before the zone, a person standing in it: with 0.5 s of reaction the option needs
    5 + 5.56 <= 14 m of room (kept); with 1.5 s, 15 + 5.56 > 14: it brakes at 4.5 m/s^2 (it stops within
    100 / 9 = 11.1 <= 15 m), 10 - 4.5 * 0.5 = 7.75."""
    scenario, finder = crosswalk
    pairs = pairs_of(finder, 15.0, 10.0, STANDING_IN_BAND)
    assert decide(pairs, 10.0, scenario) == ("keep-option", pytest.approx(10.0), True)
    slow = scenario.with_overrides(**{"envelope.reaction_s": 1.5})
    assert decide(pairs, 10.0, slow) == ("brake", pytest.approx(7.75), True)


def test_the_comfortable_deceleration_is_the_vtypes_decel(crosswalk) -> None:
    """At 8 m/s, 8 m before the zone: no option (7 < 4 + 3.56 m); at 4.5 m/s^2 it stops within 64 / 9 = 7.1 <= 8 m:
    a brake to 8 - 2.25 = 5.75. At 3.0 m/s^2 it would need 64 / 6 = 10.7 m: only an emergency stop, 8 - 4.5 = 3.5."""
    scenario, finder = crosswalk
    pairs = pairs_of(finder, 8.0, 8.0, STANDING_IN_BAND)
    assert decide(pairs, 8.0, scenario) == ("brake", pytest.approx(5.75), True)
    gentle = scenario.with_overrides(**{"vehicles.decel_mps2": 3.0})
    assert decide(pairs, 8.0, gentle) == ("emergency", pytest.approx(3.5), True)


def test_the_maximum_deceleration_is_the_vtypes_emergency_decel(crosswalk) -> None:
    """At 10 m/s, 6 m before the zone: at 9 m/s^2 it stops within 5.56 <= 6 m (can stop), at 7 m/s^2 it needs
    7.14 m (cannot). Either way an emergency stop (the person is in the band): 10 - 4.5 = 5.5, or 10 - 3.5 = 6.5."""
    scenario, finder = crosswalk
    pairs = pairs_of(finder, 6.0, 10.0, STANDING_IN_BAND)
    assert decide(pairs, 10.0, scenario) == ("emergency", pytest.approx(5.5), True)
    weak = scenario.with_overrides(**{"vehicles.emergency_decel_mps2": 7.0})
    assert decide(pairs, 10.0, weak) == ("emergency", pytest.approx(6.5), False)


def test_the_stop_margin_is_the_scenarios(crosswalk) -> None:
    """At 10 m/s, 12 m before the zone: a 1 m margin leaves 11 >= 10.56 m (option kept); a 2 m margin 10 < 10.56:
    a brake (stops within 11.1 <= 12 m), 7.75."""
    scenario, finder = crosswalk
    pairs = pairs_of(finder, 12.0, 10.0, STANDING_IN_BAND)
    assert decide(pairs, 10.0, scenario) == ("keep-option", pytest.approx(10.0), True)
    wide = scenario.with_overrides(**{"envelope.stop_margin_m": 2.0})
    assert decide(pairs, 10.0, wide) == ("brake", pytest.approx(7.75), True)


def test_the_assumption_is_the_scenarios(crosswalk) -> None:
    """A person first seen at the south end, now 2.6 m north of the lane's centre line walking on: 0.76 m past the
    band. Walking: it does not come back (free). Worst case: it may, in 0.76 / 1.3 = 0.59 s, before the car at
    10 m/s clears (2.1 s); 12 m out the car keeps the option (11 >= 10.56)."""
    scenario, finder = crosswalk
    walker = Person(("SC", "CN"))
    pairs_of(finder, 12.0, 10.0, {**STANDING_IN_BAND, tc.VAR_POSITION: (1.5, -2.6), tc.VAR_SPEED: 1.3}, walker)
    pairs = pairs_of(finder, 12.0, 10.0, {**STANDING_IN_BAND, tc.VAR_POSITION: (1.5, 1.0), tc.VAR_SPEED: 1.3}, walker)
    assert pairs["band_high"][0] - pairs["person_across"][0] == pytest.approx(-0.76, abs=2e-3)
    assert decide(pairs, 10.0, scenario)[0] == "free"
    worst = scenario.with_overrides(**{"envelope.assumption": "worst-case"})
    assert decide(pairs, 10.0, worst) == ("keep-option", pytest.approx(10.0), True)


def test_acceleration_to_clear_first_is_credited_only_when_given(crosswalk) -> None:
    """At 5 m/s, 30 m to clear (21 m before the zone), commanded FAST; the person enters in 6.64 / 1.3 = 5.11 s.
    Credited 2.6 m/s^2 it clears in (sqrt(25 + 2 * 2.6 * 30) - 5) / 2.6 = 3.25 s: free. Without (the default) it
    takes 30 / 5 = 6 s; credited even 1 m/s^2, sqrt(85) - 5 = 4.2 s would do: without credit it keeps the option."""
    scenario, finder = crosswalk
    pairs = pairs_of(finder, 30.0 - 8.98, 5.0, APPROACHING)
    assert decide(pairs, FAST, scenario, accel=2.6) == ("free", pytest.approx(FAST), True)
    assert decide(pairs, FAST, scenario) == ("keep-option", pytest.approx(FAST), True)
    assert decide(pairs, FAST, scenario, accel=0.0) == ("keep-option", pytest.approx(FAST), True)


def test_the_car_is_not_assumed_to_speed_up_faster_than_its_vtype(crosswalk) -> None:
    """At 5 m/s commanded FAST, 10 m before a person standing in the zone: within the 0.5 s reaction it reaches at
    most 5 + 2.6 * 0.5 = 6.3 m/s, needing 3.15 + 2.2 <= 9 m: the option holds at the command itself (13.89). A car
    that could jump to 13.89 at once would need 6.9 + 10.7 > 9 m and be held at its 5 m/s."""
    scenario, finder = crosswalk
    pairs = pairs_of(finder, 10.0, 5.0, STANDING_IN_BAND)
    assert decide(pairs, FAST, scenario) == ("keep-option", pytest.approx(FAST), True)


def test_a_corner_the_body_cuts_comes_before_the_band(crosswalk) -> None:
    """The approaching person of the acceleration test (free when credited 2.6 m/s^2: 3.25 s against 5.11 s), with
    the body's first reach on its line moved 3 m ahead of it (``reach_low``, as a turning car's corner cut gives;
    here set on the straight crossing's pair): it gets there in 3 / 1.3 = 2.3 s, before the car clears."""
    scenario, finder = crosswalk
    pairs = pairs_of(finder, 30.0 - 8.98, 5.0, APPROACHING)
    cut = {**pairs, "reach_low": pairs["person_across"] + 3.0}
    assert decide(cut, FAST, scenario, accel=2.6)[0] == "keep-option"
    assert decide(pairs, FAST, scenario, accel=2.6)[0] == "free"


def test_behind_a_stuck_leader_no_clearing_first_even_nearly_through(crosswalk) -> None:
    """The front 4 m past the conflict point (6.24 m into the zone), 2.74 m left to clear at 5 m/s: 0.55 s, long
    before the person enters (5.11 s): free. Where a stuck leader leaves no room, no clearing at all (not even at
    a crawl: at 1 m/s, 2.74 s would still beat the person): too late to stop, the car is committed."""
    scenario, finder = crosswalk
    pairs = pairs_of(finder, -4.0 - BEFORE, 5.0, APPROACHING)
    assert decide(pairs, FAST, scenario)[0] == "free"
    assert decide(pairs, FAST, scenario, can_clear=np.array([False])) == ("committed", pytest.approx(FAST), False)


@pytest.mark.parametrize("front_to_conflict, near", [(5.0, True), (8.0, False), (-15.0, True), (-16.5, False)])
def test_near_the_crossing_the_body_is_the_chord_from_its_back_to_its_front(crosswalk, front_to_conflict: float,
                                                                               near: bool) -> None:
    """A car driving 0.3 m left of its lane's centre line (y = -1.3; its path, and so its back 4.5 m behind, on
    y = -1.6): near the crossing (front less than 2.24 + 4.5 = 6.74 m before the conflict point, or less than
    6.74 + 2 * 4.5 = 15.74 m past it) its body is the chord (4.5, 0.3): atan2(4.5, 0.3) = 86.19 deg clockwise from
    north, sqrt(4.5**2 + 0.3**2) = 4.510 m long. Farther off, SUMO's heading (90 deg) and the car's length."""
    scenario, finder = crosswalk
    moved = car(front_to_conflict - BEFORE, 10.0)
    moved[tc.VAR_POSITION] = (moved[tc.VAR_POSITION][0], -1.3)
    pairs = finder.pairs({"car": moved}, {"p": APPROACHING}, {"car": Vehicle(("WC", "CE"), True)}, {"p": Person(("SC", "CN"))})
    angle, chord = envelope.body_chord(pairs, scenario["vehicles"]["length_m"], finder.paths)
    expected = (86.186, 4.510) if near else (90.0, 4.5)
    assert (angle[0], chord[0]) == pytest.approx(expected, abs=1e-3)


@pytest.mark.parametrize("edge", ["before", "after"])
def test_exactly_at_the_near_windows_edges_the_heading_still_serves(crosswalk, edge: str) -> None:
    """The window of the test above is open: a front exactly zone_before + 4.5 m before the conflict point, or exactly
    zone_after + 9 m past it (as the pair measures them), gets SUMO's heading and the length, not the chord."""
    scenario, finder = crosswalk

    def pairs_at(position: float) -> dict[str, np.ndarray]:
        moved = {**car(0.0, 10.0), tc.VAR_LANEPOSITION: position, tc.VAR_POSITION: (position - 250.0, -1.3)}
        return finder.pairs({"car": moved}, {"p": APPROACHING}, {"car": Vehicle(("WC", "CE"), True)}, {"p": Person(("SC", "CN"))})

    measured = pairs_at(240.0)
    limit = measured["zone_before"][0] + 4.5 if edge == "before" else -(measured["zone_after"][0] + 2 * 4.5)
    pairs = pairs_at(CONFLICT - limit)
    assert pairs["vehicle_distance"][0] == limit, "the front is exactly on the edge"
    angle, chord = envelope.body_chord(pairs, scenario["vehicles"]["length_m"], finder.paths)
    assert (angle[0], chord[0]) == pytest.approx((90.0, 4.5))
