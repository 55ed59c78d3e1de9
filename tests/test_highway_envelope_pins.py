"""Pins of the crosswalk envelope's geometry and limits (``chicken_traffic.highway.envelope``), on real highway-env
vehicles and pedestrians placed on a real ``Crosswalk-v0`` road, worked out by hand.

The default scene: the crosswalk at x = 200, 4 m wide (near edge 198); lanes 4 m wide centred on y = 0 and 4;
vehicles 5 x 2 m, pedestrians 0.8 m; 15 frames a second (frame 1/15 s) and one decision a second (period and
reaction 1 s); decelerations 5 (comfortable) and 6 (maximum) m/s^2; stop margin 1 m; FAST walk 1.4 m/s.
A vehicle heading along +x at ``x`` with speed ``v`` is ``198 - (x + 2.5) - 1.5 v / 15`` from the crosswalk and
clears it after ``4 + 5 + 1.5 v / 15``; a pedestrian's band is ``1.0 + 0.4 + 1.4 / 15 = 1.4933`` either side of the
vehicle's centre line. At 10 m/s: 1 m of allowance; a stop takes 100 / 12 = 8.33 m at the maximum, 10 m comfortably.
"""

from __future__ import annotations

import math
import os

os.environ["SDL_VIDEODRIVER"] = "dummy"  # before pygame is imported
os.environ["SDL_AUDIODRIVER"] = "dummy"

import gymnasium
import numpy as np
import pytest

import chicken_traffic  # noqa: F401  registers the environment
from chicken_traffic.highway.envelope import EnvelopeSettings, PairRecord, RoadEnvelope, half_extents, pair_geometry, settings_from_config
from chicken_traffic.highway.pedestrian import Pedestrian
from chicken_traffic.highway.vehicles import ChickenIDMVehicle

ENV_ID = "chicken_traffic/Crosswalk-v0"
BAND = 1.0 + 0.4 + 1.4 / 15


@pytest.fixture(scope="module")
def base():
    """A reset ``Crosswalk-v0`` with no traffic: its road, crosswalk and settings; tests place their own bodies."""
    env = gymnasium.make(ENV_ID, config={"vehicles_count": 0, "pedestrian_rate": 0.0})
    env.reset(seed=0)
    return env.unwrapped


def vehicle(base, x: float, speed: float, y: float = 0.0, multiplier: float = 1.0) -> ChickenIDMVehicle:
    """A Chicken IDM vehicle heading along +x at (x, y), its target speed 10 m/s."""
    v = ChickenIDMVehicle(base.road, np.array([x, y]), heading=0.0, speed=speed, target_speed=10.0)
    v.speed_multiplier = multiplier
    return v


def pedestrian(base, y: float, north: bool = True, x: float = 200.0) -> Pedestrian:
    """A pedestrian on the crosswalk at (x, y) walking at FAST (1.4 m/s) toward +y (``north``) or -y."""
    return Pedestrian(base.road, np.array([x, y]), math.pi / 2 if north else -math.pi / 2, 1.4)


def test_settings_follow_the_configuration(base) -> None:
    """Period and frame are the inverses of the policy and simulation frequencies; the rest is the config's own."""
    config = {**base.config, "policy_frequency": 2, "simulation_frequency": 10, "envelope_reaction_s": 0.3, "safety": "none",
              "vehicle_decel_mps2": 4.0, "vehicle_emergency_decel_mps2": 7.0, "envelope_stop_margin_m": 1.5,
              "envelope_assumption": "worst-case", "pedestrian_fast_speed": 1.2}
    assert settings_from_config(config) == EnvelopeSettings(
        enforce=False, period=0.5, frame=0.1, pedestrian_fast_speed=1.2, comfort_decel_mps2=4.0, max_decel_mps2=7.0,
        reaction_s=0.3, stop_margin_m=1.5, assumption="worst-case")
    assert settings_from_config(base.config).enforce is True


@pytest.mark.parametrize("heading, along_x, along_y", [
    (0.0, 2.5, 1.0),
    (math.pi / 2, 1.0, 2.5),
    (math.pi / 6, (5 * math.sqrt(3) / 2 + 2 * 0.5) / 2, (5 * 0.5 + 2 * math.sqrt(3) / 2) / 2),
    (-math.pi / 6, (5 * math.sqrt(3) / 2 + 2 * 0.5) / 2, (5 * 0.5 + 2 * math.sqrt(3) / 2) / 2),
])
def test_half_extents_of_a_rotated_car(heading: float, along_x: float, along_y: float) -> None:
    """A 5 x 2 m rectangle rotated by ``heading``: half of (5 |cos| + 2 |sin|) along x, (5 |sin| + 2 |cos|) along y."""
    x, y = half_extents(np.array([5.0]), np.array([2.0]), np.array([heading]))
    assert (x[0], y[0]) == pytest.approx((along_x, along_y))


def test_pair_geometry_by_hand(base) -> None:
    """A car at x = 180 at 9 m/s (0.9 m of allowance): 198 - 182.5 - 0.9 = 14.6 m from the crosswalk, 4 + 5 + 0.9 = 9.9
    to clear it. A pedestrian 3 m south of its lane walking north: the band 1.4933 either side: 1.5067 to its near
    edge, 4.4933 to its far one. One rolling back (-0.2 m/s) counts as standing: no allowance, 198 - 162.5."""
    settings = settings_from_config(base.config)
    cars = [vehicle(base, 180.0, 9.0), vehicle(base, 160.0, -0.2, y=4.0)]
    people = [pedestrian(base, -3.0), pedestrian(base, 6.0, north=False)]
    people[1].crashed = True  # a crashed pedestrian stands
    g = pair_geometry(cars, people, base.road.crosswalk, settings)
    assert g["vehicle_distance"] == pytest.approx([14.6, 14.6, 35.5, 35.5])
    assert g["clear_length"] == pytest.approx([9.9, 9.9, 9.0, 9.0])
    assert g["vehicle_speed"] == pytest.approx([9.0, 9.0, 0.0, 0.0])
    # across: (walking sign) * (pedestrian y - vehicle y): -3, -(6 - 0), -7, -(6 - 4)
    assert g["across"] == pytest.approx([-3.0, -6.0, -7.0, -2.0])
    assert g["pedestrian_near"] == pytest.approx([3.0 - BAND, 6.0 - BAND, 7.0 - BAND, 2.0 - BAND])
    assert g["pedestrian_far"] == pytest.approx([3.0 + BAND, 6.0 + BAND, 7.0 + BAND, 2.0 + BAND])
    assert g["band_half"] == pytest.approx([BAND] * 4)
    assert g["pedestrian_speed"] == pytest.approx([1.4, 0.0, 1.4, 0.0])


def test_a_slow_car_gets_no_minimum_speed_allowance(base) -> None:
    """At 0.5 m/s the allowance is 1.5 * 0.5 / 15 = 0.05 m: 198 - 182.5 - 0.05 and 9 + 0.05 to clear."""
    g = pair_geometry([vehicle(base, 180.0, 0.5)], [pedestrian(base, -3.0)], base.road.crosswalk, settings_from_config(base.config))
    assert (g["vehicle_distance"][0], g["clear_length"][0], g["vehicle_speed"][0]) == pytest.approx((15.45, 9.05, 0.5))


def test_a_committed_chicken_vehicle_clears_at_its_speed_despite_slow(base) -> None:
    """A Chicken IDM car at 10 m/s under SLOW (command 5) 2 m before the crosswalk (x = 192.5): it cannot stop
    (8.33 m). A pedestrian 2 m south walking north (0.51 m from the band: 0.36 s, the car needs 1.2 s to clear):
    committed, it holds 10 m/s. A second one 2 m north walking away is past the band (free, cap 5): it must not slow
    the committed car onto the crossing. SLOW is dropped, the car's own IDM drives it (not held)."""
    envelope = RoadEnvelope(settings_from_config(base.config))
    car = vehicle(base, 192.5, 10.0, multiplier=0.5)
    envelope.decide([car], [pedestrian(base, -2.0), pedestrian(base, 2.0)], base.road.crosswalk)
    assert envelope.limits == {car: (pytest.approx(10.0), 5.0, False)}
    assert car.speed_multiplier == 1.0


def test_a_committed_ego_is_held_at_its_speed(base) -> None:
    """The same commitment for a speed-controlled vehicle (the ego's kind): held at no less than its speed."""
    ego = base.vehicle
    ego.position, ego.heading, ego.speed, ego.target_speed = np.array([192.5, 0.0]), 0.0, 10.0, 10.0
    envelope = RoadEnvelope(settings_from_config(base.config))
    envelope.decide([ego], [pedestrian(base, -2.0)], base.road.crosswalk)
    assert envelope.limits == {ego: (pytest.approx(10.0), 5.0, True)}


def test_an_emergency_allows_the_maximum_deceleration_to_that_vehicle_only(base) -> None:
    """Car A at 10 m/s 9 m before the crosswalk (x = 185.5), a pedestrian on its centre line walking on (it leaves in
    1.4933 / 0.7 = 2.1 s, A arrives in 0.9 s): it can stop (8.33 <= 9) but not comfortably (10 > 9): emergency,
    10 - 6 = 4 m/s at up to 6 m/s^2. Car B in the next lane, 20 m out (x = 174.5), the pedestrian 4 m short of its
    lane: after one more second at 10 m/s it still has 19 - 10 >= 8.33: the option kept, 10 at 5 m/s^2."""
    envelope = RoadEnvelope(settings_from_config(base.config))
    a, b = vehicle(base, 185.5, 10.0), vehicle(base, 174.5, 10.0, y=4.0)
    envelope.decide([a, b], [pedestrian(base, 0.0)], base.road.crosswalk)
    assert envelope.limits == {a: (pytest.approx(4.0), 6.0, False), b: (pytest.approx(10.0), 5.0, False)}
    assert [r.emergency_stop for r in envelope.records.values()] == [True, False]


def test_a_crashed_vehicle_gets_no_limit_and_does_not_stop_the_others(base) -> None:
    """The first car has crashed: skipped; the second (the emergency of the test above) is still limited."""
    envelope = RoadEnvelope(settings_from_config(base.config))
    wreck, a = vehicle(base, 185.5, 10.0, y=4.0), vehicle(base, 185.5, 10.0)
    wreck.crashed = True
    envelope.decide([wreck, a], [pedestrian(base, 0.0)], base.road.crosswalk)
    assert envelope.limits == {a: (pytest.approx(4.0), 6.0, False)}


def test_a_non_committed_slow_vehicle_keeps_its_slow(base) -> None:
    """Car B of the emergency test under SLOW (0.5): it keeps the option, is not committed, so its SLOW stays and its
    cap is its modulated command, 5 m/s. Only a committed Chicken IDM vehicle has SLOW dropped."""
    envelope = RoadEnvelope(settings_from_config(base.config))
    b = vehicle(base, 174.5, 10.0, y=4.0, multiplier=0.5)
    envelope.decide([b], [pedestrian(base, 0.0)], base.road.crosswalk)
    assert envelope.limits == {b: (pytest.approx(5.0), 5.0, False)} and b.speed_multiplier == 0.5


def test_deciding_ends_the_due_flag_and_nothing_to_pair_sets_no_limit(base) -> None:
    """``decide`` runs on the period's first frame: afterwards it is no longer due. Without vehicles or without
    pedestrians there is no pair: no limit, no record."""
    envelope = RoadEnvelope(settings_from_config(base.config), due=True)
    envelope.decide([vehicle(base, 185.5, 10.0)], [pedestrian(base, 0.0)], base.road.crosswalk)
    assert envelope.due is False and len(envelope.limits) == 1
    for vehicles, pedestrians in (([vehicle(base, 185.5, 10.0)], []), ([], [pedestrian(base, 0.0)])):
        empty = RoadEnvelope(settings_from_config(base.config), due=True)
        empty.decide(vehicles, pedestrians, base.road.crosswalk)
        assert (empty.due, empty.limits, empty.records) == (False, {}, {})


def test_an_acceleration_driven_ego_is_commanded_where_its_acceleration_takes_it_in_a_period() -> None:
    """Under ContinuousAction the ego's command is its speed after one period (1 s) at its action's acceleration:
    8 + 2 * 1 = 10 m/s. Far from the crosswalk (x = 100) with a pedestrian past the band, free: capped at that."""
    env = gymnasium.make(ENV_ID, config={"vehicles_count": 0, "pedestrian_rate": 0.0, "action": {
        "type": "ContinuousAction", "longitudinal": True, "lateral": False, "speed_range": [0, 12]}})
    env.reset(seed=0)
    base = env.unwrapped
    ego = base.vehicle
    ego.position, ego.heading, ego.speed = np.array([100.0, 0.0]), 0.0, 8.0
    ego.action = {"acceleration": 2.0, "steering": 0.0}
    envelope = RoadEnvelope(settings_from_config(base.config))
    envelope.decide([ego], [pedestrian(base, 3.0)], base.road.crosswalk)
    assert envelope.limits == {ego: (pytest.approx(10.0), 5.0, False)}


def test_a_pairs_record_persists_across_decisions(base) -> None:
    """An emergency stop (the emergency test's car) is remembered when the next decision no longer is one."""
    envelope = RoadEnvelope(settings_from_config(base.config))
    a, person = vehicle(base, 185.5, 10.0), pedestrian(base, 0.0)
    envelope.decide([a], [person], base.road.crosswalk)
    a.position, a.speed = np.array([100.0, 0.0]), 0.0  # standing far off: no emergency now
    envelope.decide([a], [person], base.road.crosswalk)
    (record,) = envelope.records.values()
    assert (record.emergency_stop, record.envelope_brake, record.broke_assumption) == (True, False, False)


def test_an_envelope_brake_is_remembered_and_is_not_an_emergency(base) -> None:
    """At 10 m/s 15 m before the crosswalk (x = 179.5), a pedestrian on its centre line walking on (out of the band in
    2.1 s, the car there in 1.5 s): no option (14 - 10 < 8.33) but a comfortable stop (10 <= 15): a brake. The next
    decision, standing far off, is none; the brake stays counted."""
    envelope = RoadEnvelope(settings_from_config(base.config))
    car, person = vehicle(base, 179.5, 10.0), pedestrian(base, 0.0)
    envelope.decide([car], [person], base.road.crosswalk)
    assert envelope.limits == {car: (pytest.approx(5.0), 5.0, False)}  # 10 - 5 * 1
    car.position, car.speed = np.array([100.0, 0.0]), 0.0
    envelope.decide([car], [person], base.road.crosswalk)
    (record,) = envelope.records.values()
    assert (record.envelope_brake, record.emergency_stop) == (True, False)


def judged(base, first: tuple[float, float], then: tuple[float, float], car_x: tuple[float, float] = (100.0, 100.0)) -> tuple[bool, bool]:
    """The record of one pair after two decisions: the pedestrian at y = first[0] walking north at first[1] m/s,
    then at then[0] at then[1]; the car at 10 m/s at car_x[0], then car_x[1]."""
    envelope = RoadEnvelope(settings_from_config(base.config))
    car, person = vehicle(base, car_x[0], 10.0), pedestrian(base, first[0])
    person.speed = first[1]
    envelope.decide([car], [person], base.road.crosswalk)
    car.position = np.array([car_x[1], 0.0])
    person.position, person.speed = np.array([200.0, then[0]]), then[1]
    envelope.decide([car], [person], base.road.crosswalk)
    (record,) = envelope.records.values()
    return record.broke_assumption, record.vehicle_could_stop_then


@pytest.mark.parametrize("first, then, broke", [
    ((-5.0, 1.4), (-4.9, 1.4), False),  # walking on at FAST toward the band
    ((-5.0, 1.4), (-4.9, 2.0), True),  # faster than FAST (1.4 + 0.05)
    ((-0.5, 1.4), (-0.4, 0.3), True),  # slowing in the band below min(1.4, 0.7) - 0.05
    ((-0.5, 1.4), (-0.4, 0.7), False),  # slowing to SLOW in the band is allowed
    ((2.0, 1.4), (1.0, 1.4), True),  # back into the band (edge 1.4933) from past it
])
def test_what_breaks_the_assumption_on_the_crosswalk(base, first, then, broke: bool) -> None:
    """The car 94.5 m out (x = 100) can stop throughout: a break is recorded with the car able to stop then."""
    assert judged(base, first, then) == ((True, True) if broke else (False, False))


def test_only_the_first_break_is_judged(base) -> None:
    """First seen past the band while the car (x = 192.5, 2 m out at 10 m/s) can no longer stop: that sight breaks
    the assumption, the car unable to stop. Coming back into the band later, with the car far off and able to stop,
    does not change that judgement."""
    assert judged(base, (2.0, 1.4), (1.0, 1.4), car_x=(192.5, 100.0)) == (True, False)


@pytest.mark.parametrize("x, y, touching", [
    (102.8, 1.3, True),  # its square (x 2.4..3.2, y 0.9..1.7 from the car's centre) overlaps the car's front-left corner
    (103.5, 0.0, True),  # 0.6 m ahead of the front: the car covers 10 / 15 = 0.67 m in the frame
    (103.9, 0.0, False),  # 1.0 m ahead: not within the frame
])
def test_a_contact_is_touching_now_or_within_the_frame(base, x: float, y: float, touching: bool) -> None:
    """A car at (100, 0) at 10 m/s, 5 x 2 m; a pedestrian of 0.8 m standing at (x, y); a far one at (100, 30) in the
    same call (its distance must not hide the near one)."""
    envelope = RoadEnvelope(settings_from_config(base.config))
    car, near, far = vehicle(base, 100.0, 10.0), pedestrian(base, y, x=x), pedestrian(base, 30.0, x=100.0)
    near.speed = far.speed = 0.0
    envelope.decide([car], [near, far], base.road.crosswalk)
    envelope.record_contacts([car], [near, far], 1 / 15)
    assert (envelope.records[car, near].contact, envelope.records[car, far].contact) == (touching, False)


def test_a_pair_already_in_contact_does_not_stop_the_others_from_being_checked(base) -> None:
    """Two pedestrians touching the car's front-left corner, the first already in contact from an earlier frame:
    the second's contact is still recorded."""
    envelope = RoadEnvelope(settings_from_config(base.config))
    car, first, second = vehicle(base, 100.0, 10.0), pedestrian(base, 1.3, x=102.8), pedestrian(base, -1.3, x=102.8)
    first.speed = second.speed = 0.0
    envelope.decide([car], [first, second], base.road.crosswalk)
    envelope.record_contacts([car], [first], 1 / 15)
    assert (envelope.records[car, first].contact, envelope.records[car, second].contact) == (True, False)
    envelope.record_contacts([car], [first, second], 1 / 15)
    assert envelope.records[car, second].contact is True


def test_metrics_count_each_pair_once_by_role_and_fault(base) -> None:
    """Ego: one contact it could have avoided. Traffic (two cars, four pairs): one contact caused by the pedestrian
    (it broke the assumption when the car could no longer stop), two at fault, one pair without contact; emergency
    stops and brakes on two pairs each (the last pair has none: a count is a sum, not the last pair's flag)."""
    ego, car, other = base.vehicle, vehicle(base, 100.0, 10.0), vehicle(base, 90.0, 10.0)
    p, q = pedestrian(base, 0.0), pedestrian(base, 4.0)
    records = {
        (ego, p): PairRecord(ego, 0.0, 1.4, contact=True),
        (car, p): PairRecord(car, 0.0, 1.4, broke_assumption=True, vehicle_could_stop_then=False, contact=True,
                             emergency_stop=True, envelope_brake=True),
        (car, q): PairRecord(car, 0.0, 1.4, contact=True),
        (other, q): PairRecord(other, 0.0, 1.4, emergency_stop=True, envelope_brake=True),
        (other, p): PairRecord(other, 0.0, 1.4, contact=True),
    }
    counts = RoadEnvelope(settings_from_config(base.config), records=records).metrics(ego)
    assert counts == {
        "ego_collisions_vehicle_at_fault": 1, "ego_collisions_pedestrian_caused": 0, "ego_emergency_stops": 0, "ego_envelope_brakes": 0,
        "traffic_collisions_vehicle_at_fault": 2, "traffic_collisions_pedestrian_caused": 1,
        "traffic_emergency_stops": 2, "traffic_envelope_brakes": 2}
