"""Safety properties of the speed commands, and the geometry of separations and near misses."""

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from chicken_traffic.sumo import metrics, policies

anything = st.floats(allow_nan=True, allow_infinity=True)
speeds = st.floats(min_value=0.0, max_value=100.0)


@given(anything, anything)
def test_modulated_speed_is_never_faster_than_the_command(desired, multiplier):
    speed = float(policies.modulated_speed(desired, multiplier))
    assert np.isfinite(speed) and speed >= 0.0
    if np.isfinite(desired) and desired >= 0:
        assert speed <= desired
    else:
        assert speed == 0.0  # bad input stops rather than speeds up


@given(anything, anything, anything)
def test_yielding_speed_is_never_faster_than_the_command(desired, distance, decel):
    speed = float(policies.yielding_speed(desired, distance, decel))
    assert np.isfinite(speed) and 0.0 <= speed <= (desired if np.isfinite(desired) and desired >= 0 else 0.0)


@given(speeds, st.floats(min_value=0.0, max_value=500.0), st.floats(min_value=0.1, max_value=10.0))
def test_a_yielding_vehicle_can_stop_before_the_crossing(desired, distance, decel):
    speed = float(policies.yielding_speed(desired, distance, decel))
    room = max(distance - policies.STOP_MARGIN_M, 0.0)
    assert speed**2 / (2 * decel) <= room + 1e-9


@given(speeds, st.floats(min_value=0.0, max_value=500.0), st.floats(min_value=0.1, max_value=10.0), st.floats(0.0, 2.0))
def test_a_yielding_vehicle_holding_its_command_for_a_period_can_still_stop(desired, distance, decel, period):
    speed = float(policies.yielding_speed(desired, distance, decel, period))
    room = max(distance - policies.STOP_MARGIN_M, 0.0)
    assert speed * period + speed**2 / (2 * decel) <= room + 1e-6
    assert speed == pytest.approx(desired) or speed * period + speed**2 / (2 * decel) == pytest.approx(room, abs=1e-6)


def test_yielding_speed_by_hand():
    # 22 m to the crossing, 1 m margin, 4.5 m/s^2, held 0.5 s: v * 0.5 + v^2 / 9 = 21 -> v = 11.6 (continuous: 13.7)
    assert float(policies.yielding_speed(20.0, 22.0, 4.5, 0.5)) == pytest.approx(4.5 * (math.sqrt(0.25 + 42 / 4.5) - 0.5))
    assert float(policies.yielding_speed(20.0, 22.0, 4.5)) == pytest.approx(math.sqrt(2 * 4.5 * 21))


def test_a_vehicle_already_on_the_crossing_clears_it():
    assert policies.yielding_speed(13.89, -0.5, 4.5) == pytest.approx(13.89)


def test_separation_of_a_pedestrian_from_a_car():
    front, angle = np.array([10.0, 0.0]), 90.0  # heading east, front bumper at x = 10
    gap = lambda xy: float(metrics.separation(np.array(xy), front, angle, 4.5, 1.8, 0.25))
    assert gap([13.0, 0.0]) == pytest.approx(2.75)  # 3 m ahead of the bumper
    assert gap([8.0, 2.0]) == pytest.approx(1.1 - 0.25)  # beside the car: 2 m from its centre line
    assert gap([8.0, 0.0]) < 0  # under the car


def test_near_miss_needs_both_in_their_crash_boxes():
    args = dict(period=0.5, length=4.5, width=1.8, pedestrian_radius=0.25)
    near = lambda dv, dp, v=10.0, p=1.3: bool(metrics.near_miss(np.array(dv), np.array(dp), np.array(v), np.array(p), **args))
    assert near(3.0, 0.5)  # one held decision (5 m at 10 m/s) from the pedestrian's line, pedestrian on the lane
    assert not near(3.0, 0.5, v=0.0)  # standing at the line
    assert not near(3.0, 3.0)  # pedestrian still on the kerb
    assert near(-2.0, 0.0, v=5.0)  # the car's body over the pedestrian's path
    assert not near(-6.0, 0.0)  # the car has left it


# ttc-margin: Autoware's crosswalk pass judge with its documented defaults (scenario [ttc_margin]).
def ttc_passes(dv, v, dp, p, stopped=0.0, **changes):
    from chicken_traffic.sumo.scenario import default_config

    settings = {**default_config()["ttc_margin"], **changes}
    return bool(policies.ttc_margin_passes(np.array(dv), np.array(v), np.array(dp), np.array(p), np.array(stopped), settings))


def test_ttc_margin_passes_first_only_with_the_full_margin():
    # TTC = (50 - 3) / 13.89 = 3.3837 s; passing first needs TTV > 3.3837 + 4 + 0.5 = 7.8837 s,
    # TTV = dp / max(1.3, 1.39): dp > 10.958 m
    assert not ttc_passes(50.0, 13.89, 10.0, 1.3)  # TTV 7.19 s: too close in time, yield
    assert not ttc_passes(50.0, 13.89, 10.95, 1.3)  # just inside the margin
    assert ttc_passes(50.0, 13.89, 10.97, 1.3)  # just outside
    assert not ttc_passes(50.0, 13.89, 10.97, 1.3, ego_pass_first_margin_s=5.0)  # the margin is a setting


def test_ttc_margin_passes_later_counts_a_standing_vehicle_at_its_minimum_speed():
    # TTC = (40 - 3) / max(0, 1.38) = 26.81 s; TTV = 1 / 1.39 = 0.72 s; 0.72 + 13.5 = 14.2 < 26.81
    assert ttc_passes(40.0, 0.0, 1.0, 1.3)
    # TTC = (20 - 3) / 1.38 = 12.32 s < 14.2 s: the pedestrian is not far enough ahead, yield
    assert not ttc_passes(20.0, 0.0, 1.0, 1.3)


def test_ttc_margin_ignores_a_standing_pedestrian_after_the_no_intention_timeout():
    # vehicle 5 m away (TTC 1.45 s), pedestrian 3 m away standing: timeout interp(3, [1, 5], [1, 0]) = 0.5 s
    assert not ttc_passes(5.0, 0.0, 3.0, 0.1, stopped=0.4)
    assert ttc_passes(5.0, 0.0, 3.0, 0.1, stopped=0.5)
    assert not ttc_passes(5.0, 0.0, 3.0, 0.3, stopped=60.0)  # walking (>= 0.25 m/s): never ignored
    assert not ttc_passes(5.0, 0.0, 0.5, 0.1, stopped=0.9)  # closer than 1 m: the full 1 s
    assert ttc_passes(5.0, 0.0, 0.5, 0.1, stopped=1.0)


@given(anything, anything, anything, anything)
def test_ttc_margin_yields_on_nan_input(dv, v, dp, p):
    values = [dv, v, dp, p]
    if any(np.isnan(x) for x in values):
        assert not ttc_passes(dv, v, dp, p, stopped=float("nan"))


def test_every_commanding_policy_has_a_rule_and_sumo_default_has_none():
    assert policies.VEHICLE_POLICIES["sumo-default"].commands is False
    assert all(p.rule is not None for name, p in policies.VEHICLE_POLICIES.items() if name != "sumo-default")
    assert [n for n, p in policies.VEHICLE_POLICIES.items() if p.plays_chicken] == ["chicken"]
