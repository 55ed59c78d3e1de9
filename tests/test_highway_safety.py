"""Safety invariants of the highway adapter's speed modulation (hypothesis property tests).

Never faster than the command it modulates; no crash of the simulation loop on a bad multiplier,
which stops the vehicle (the core's ``clean_multiplier``); an invalid ego action is one clear error
that changes nothing.
"""

import math

import gymnasium
import numpy as np
import pytest
from highway_env.road.road import Road, RoadNetwork
from highway_env.vehicle.behavior import IDMVehicle
from hypothesis import given
from hypothesis import strategies as st

import chicken_traffic  # noqa: F401  registers the environment
from chicken_traffic import ChickenInputError
from chicken_traffic.highway.action import ChickenAction
from chicken_traffic.highway.vehicles import ChickenIDMVehicle, safe_multiplier

ANYTHING = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**6, 10**6), st.text(max_size=5), st.none(),
                     st.booleans(), st.lists(st.floats(), max_size=2))


def scene(vehicle_class, speed, target_speed, gap, front_speed, lanes):
    """A road with one vehicle under test at x = 100 and, when gap is not None, a leader ahead."""
    road = Road(RoadNetwork.straight_road_network(lanes, speed_limit=30.0), np_random=np.random.RandomState(0))
    vehicle = vehicle_class(road, [100.0, 0.0], speed=speed, target_speed=target_speed, enable_lane_change=lanes > 1)
    road.vehicles.append(vehicle)
    if gap is not None:
        road.vehicles.append(IDMVehicle(road, [100.0 + gap, 0.0], speed=front_speed))
    return vehicle


@given(speed=st.floats(0, 40), target_speed=st.floats(0.1, 40), gap=st.one_of(st.none(), st.floats(3, 200)),
       front_speed=st.floats(0, 40), multiplier=st.one_of(st.floats(allow_nan=True, allow_infinity=True), ANYTHING),
       lanes=st.integers(1, 3))
def test_modulated_idm_is_never_faster_than_plain_idm(speed, target_speed, gap, front_speed, multiplier, lanes):
    plain = scene(IDMVehicle, speed, target_speed, gap, front_speed, lanes)
    modulated = scene(ChickenIDMVehicle, speed, target_speed, gap, front_speed, lanes)
    modulated.enable_lane_change = plain.enable_lane_change
    modulated.speed_multiplier = multiplier
    plain.act()
    modulated.act()
    assert 0.0 <= modulated.speed_multiplier <= 1.0
    assert modulated.action["acceleration"] <= plain.action["acceleration"] + 1e-9
    assert modulated.action["steering"] == plain.action["steering"]
    assert modulated.target_speed == target_speed  # the command itself is left alone


@given(speed=st.floats(0, 40), target_speed=st.floats(1, 40))
def test_slow_brakes_towards_the_modulated_speed(speed, target_speed):
    vehicle = scene(ChickenIDMVehicle, speed, target_speed, None, 0.0, 1)
    vehicle.speed_multiplier = 0.5
    vehicle.act()
    if speed > 0.5 * target_speed * 1.01:
        assert vehicle.action["acceleration"] < 0


@given(value=ANYTHING)
def test_safe_multiplier_never_raises_stays_in_unit_interval_and_stops_on_junk(value):
    result = safe_multiplier(value)
    assert 0.0 <= result <= 1.0
    try:  # one number, or text that reads as one (numpy's conversion, as Python's float)
        number = float(value) if isinstance(value, (bool, int, float, str)) else math.nan
    except ValueError:
        number = math.nan
    if math.isnan(number):  # NaN, None, other text, lists: not one number, so the vehicle stops (it used to get full speed)
        assert result == 0.0
    else:
        assert result == min(max(number, 0.0), 1.0)  # +inf: 1.0, -inf: 0.0


@pytest.mark.parametrize("junk", [float("nan"), None, "fast", [0.5, 0.5]])
def test_an_invalid_multiplier_brings_the_vehicle_to_a_stop(junk):
    """On highway-env's own road and IDM: a vehicle given junk brakes to a standstill and stays there."""
    vehicle = scene(ChickenIDMVehicle, 10.0, 10.0, None, 0.0, 1)
    vehicle.speed_multiplier = junk
    speeds, xs = [], []
    for _ in range(15 * 10):  # 10 s at highway-env's 15 Hz
        vehicle.act()
        vehicle.step(1 / 15)
        speeds.append(vehicle.speed)
        xs.append(vehicle.position[0])
    assert vehicle.speed_multiplier == 0.0
    assert speeds[14] < 10.0 - 0.9 * IDMVehicle.ACC_MAX  # braking hard from the first second
    # standing for the last 5 s: highway-env's IDM asked for 0 m/s chatters about it by +-0.2 m/s, in place
    assert max(np.abs(speeds[-75:])) <= 0.25 and abs(xs[-1] - xs[-75]) < 0.1
    assert xs[-1] - 100.0 < 10.0**2 / (2 * 0.9 * IDMVehicle.ACC_MAX) + 1.0  # stopped within its braking distance


# The real environment, reset once: ChickenAction drives its ego, which every example resets to FAST.
CROSSWALK = gymnasium.make("chicken_traffic/Crosswalk-v0", config={"pedestrians_count": 0, "pedestrian_rate": 0.0, "vehicles_count": 0}).unwrapped
CROSSWALK.reset(seed=0)


@given(fast=st.floats(0.1, 40), slow_multiplier=st.floats(0.01, 1), action=st.one_of(st.sampled_from([0, 1, np.int64(1), np.array(0)]), ANYTHING))
def test_ego_action_never_targets_above_fast_and_rejects_junk(fast, slow_multiplier, action):
    ego = CROSSWALK.vehicle
    ego.target_speed = fast
    action_type = ChickenAction(CROSSWALK, fast_speed=fast, slow_multiplier=slow_multiplier)
    try:
        valid = np.asarray(action).ndim == 0 and np.asarray(action).item() in (0, 1) and not isinstance(action, (bool, str))
    except (TypeError, ValueError):
        valid = False
    if valid:
        action_type.act(action)
        assert ego.target_speed == pytest.approx(fast * (slow_multiplier if int(np.asarray(action).item()) == 1 else 1.0))
        assert ego.target_speed <= fast
    else:
        with pytest.raises(ChickenInputError, match=r"^action must be 0 \(FAST\) or 1 \(SLOW\), got "):
            action_type.act(action)
        assert ego.target_speed == fast


def test_slow_multiplier_outside_unit_interval_is_rejected():
    with pytest.raises(ChickenInputError, match="slow_multiplier"):
        ChickenAction(CROSSWALK, slow_multiplier=1.5)
