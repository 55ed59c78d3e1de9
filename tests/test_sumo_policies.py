"""Safety properties of the speed commands, and the geometry of separations and near misses."""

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
