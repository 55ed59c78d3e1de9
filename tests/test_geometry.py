"""Pins of the conflict-point geometry (``chicken_traffic.geometry``) at its boundaries.

Every expected value is worked out by hand in the test (paths along the axes, binary-exact
coordinates), or by a second, independent formula (the crossing of a ray with the x axis).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from chicken_traffic.geometry import first_conflict, path_progress

UP = (0.0, 1.0)
"""Unit heading +y: a pedestrian crossing a path along the x axis."""
EAST = (1.0, 0.0)
L_PATH = [(0.0, 0.0), (4.0, 0.0), (4.0, 4.0)]
"""4 m east, then 4 m north: arc length 4 at the corner."""


def conflict(path, vehicle, pedestrian, heading=UP) -> tuple[float, float, tuple[float, float]]:
    """first_conflict of one (path, vehicle, pedestrian) as plain floats."""
    vd, pd, xy = first_conflict(np.array([path], dtype=float), np.array([vehicle], dtype=float),
                                np.array([pedestrian], dtype=float), np.array([heading], dtype=float))
    return float(vd[0]), float(pd[0]), (float(xy[0, 0]), float(xy[0, 1]))


def progress(path, vehicle) -> float:
    return float(path_progress(np.array([path], dtype=float), np.array([vehicle], dtype=float))[0][0])


@pytest.mark.parametrize(
    "vehicle, expected",
    [
        ((2.0, 0.0), 0.0),  # crossing at x = 2 exactly where the vehicle is: arc == progress counts
        ((1.75, 0.0), 0.25),
        ((2.25, 0.0), math.nan),  # passed it by 0.25 m: behind, no negative distance
    ],
)
def test_a_crossing_counts_from_the_vehicles_own_position_not_behind_it(vehicle: tuple[float, float], expected: float) -> None:
    """The pedestrian from (2, -1) walking +y crosses the path (0,0)-(8,0) at x = 2; the vehicle's
    distance is 2 - x_vehicle, 0 when the vehicle is on the crossing (``arc >= progress``, both sides)."""
    vd, pd, xy = conflict([(0.0, 0.0), (8.0, 0.0)], vehicle, (2.0, -1.0))
    if math.isnan(expected):
        assert math.isnan(vd) and math.isnan(pd) and all(map(math.isnan, xy))
    else:
        assert (vd, pd, xy) == (expected, 1.0, (2.0, 0.0))


def test_the_crossings_at_the_paths_two_ends_count_and_just_beyond_do_not() -> None:
    """u = 0 (the path's first point) and u = 1 (its last) are on the segment (``0 <= u <= 1``)."""
    path = [(0.0, 0.0), (8.0, 0.0)]
    assert conflict(path, (0.0, 0.0), (0.0, -1.0)) == (0.0, 1.0, (0.0, 0.0))
    assert conflict(path, (0.0, 0.0), (8.0, -1.0)) == (8.0, 1.0, (8.0, 0.0))
    assert math.isnan(conflict(path, (0.0, 0.0), (8.0625, -1.0))[0])
    assert math.isnan(conflict(path, (0.0, 0.0), (-0.0625, -1.0))[0])


def test_a_pedestrian_standing_on_the_path_is_at_its_conflict_point() -> None:
    """t = 0 is in front of the pedestrian (``t >= 0``): distance 0; a pedestrian just past the path
    walking on (t < 0) has no conflict."""
    path = [(0.0, 0.0), (8.0, 0.0)]
    assert conflict(path, (0.0, 0.0), (4.0, 0.0)) == (4.0, 0.0, (4.0, 0.0))
    assert math.isnan(conflict(path, (0.0, 0.0), (4.0, 0.0625))[0])


def test_the_first_crossing_ahead_is_taken_not_the_first_of_the_path() -> None:
    """U-turn (0,0)-(8,0)-(8,4)-(0,4), vehicle at x = 5 of the first leg; the pedestrian's line
    x = 3 crosses the first leg behind it (arc 3) and the last leg at arc 8 + 4 + 5 = 17: 12 m ahead."""
    u_turn = [(0.0, 0.0), (8.0, 0.0), (8.0, 4.0), (0.0, 4.0)]
    assert conflict(u_turn, (5.0, 0.0), (3.0, -1.0)) == (12.0, 5.0, (3.0, 4.0))


def test_progress_of_a_vehicle_before_the_path_start_is_zero() -> None:
    """The closest path point of (-1, 0) is the start: the crossing at x = 2 is 2 m ahead, not 3."""
    assert progress([(0.0, 0.0), (8.0, 0.0)], (-1.0, 0.0)) == 0.0
    assert conflict([(0.0, 0.0), (8.0, 0.0)], (-1.0, 0.0), (2.0, -1.0))[0] == 2.0


def test_a_vehicle_that_overshot_a_corner_measures_from_the_corner() -> None:
    """Path (0,0)-(4,0)-(4,-4) (a right turn); the vehicle at (5, 0) is 1 m past the corner, whose arc
    length is 4 (the closest path point: extending the first leg would say 5). The pedestrian from
    (2, -2) walking east crosses the second leg at (4, -2), arc 6: 2 m ahead."""
    path = [(0.0, 0.0), (4.0, 0.0), (4.0, -4.0)]
    assert progress(path, (5.0, 0.0)) == 4.0
    assert conflict(path, (5.0, 0.0), (2.0, -2.0), EAST) == (2.0, 2.0, (4.0, -2.0))


def test_a_vehicle_late_on_a_leg_belongs_to_that_leg() -> None:
    """On the L path the vehicle at (3, 0) is on the first leg (progress 3), 1 m from the corner; the
    crossing of the line y = 2 with the second leg is at arc 4 + 2 = 6: 3 m ahead."""
    assert progress(L_PATH, (3.0, 0.0)) == 3.0
    assert conflict(L_PATH, (3.0, 0.0), (2.0, 2.0), EAST) == (3.0, 2.0, (4.0, 2.0))


def test_short_segments_count_as_real_segments() -> None:
    """A path sampled every 0.5 m: the vehicle at x = 2.25 has progress 2.25 (no segment is too short
    to be measured; only zero-length ones are skipped)."""
    sampled = [(0.5 * i, 0.0) for i in range(17)]
    assert progress(sampled, (2.25, 0.0)) == 2.25
    assert conflict(sampled, (2.25, 0.0), (6.0, -1.0))[0] == 3.75


def test_repeated_points_padding_a_path_change_nothing() -> None:
    """Zero-length segments (padding) are skipped by both the progress and the crossing."""
    padded = [(0.0, 0.0), (4.0, 0.0), (4.0, 0.0), (4.0, 4.0), (4.0, 4.0)]
    assert progress(padded, (4.0, 1.0)) == 5.0
    assert conflict(padded, (4.0, 1.0), (2.0, 2.0), EAST) == (1.0, 2.0, (4.0, 2.0))


def test_each_pair_of_a_batch_uses_its_own_closest_segment() -> None:
    """Three pairs on the L path, vehicles on different legs (progress 1, 5 and 2), one crossing at
    (4, 2) (arc 6) for all: 5, 1 and 4 m ahead; the third pedestrian walks 4 m to it, the others 2."""
    paths = np.array([L_PATH] * 3)
    vehicles = np.array([(1.0, 0.0), (4.0, 1.0), (2.0, 0.0)])
    pedestrians = np.array([(2.0, 2.0), (2.0, 2.0), (0.0, 2.0)])
    vd, pd, xy = first_conflict(paths, vehicles, pedestrians, np.array([EAST] * 3))
    np.testing.assert_array_equal(vd, [5.0, 1.0, 4.0])
    np.testing.assert_array_equal(pd, [2.0, 2.0, 4.0])
    np.testing.assert_array_equal(xy, [(4.0, 2.0)] * 3)
    np.testing.assert_array_equal(path_progress(paths, vehicles)[0], [1.0, 5.0, 2.0])


def _rotate(points: np.ndarray, angle: float, shift: np.ndarray) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return points @ np.array([[c, s], [-s, c]]) + shift


@settings(max_examples=60, deadline=None)
@given(
    vehicle_x=st.floats(-2.0, 10.0), length=st.floats(1.0, 10.0),
    pedestrian=st.tuples(st.floats(-10.0, 10.0), st.floats(-10.0, 10.0)),
    bearing=st.floats(0.0, 2 * math.pi), angle=st.floats(0.0, 2 * math.pi),
    shift=st.tuples(st.floats(-100.0, 100.0), st.floats(-100.0, 100.0)),
)
def test_straight_path_matches_the_ray_crossing_of_the_x_axis_in_any_frame(
        vehicle_x: float, length: float, pedestrian: tuple[float, float], bearing: float, angle: float,
        shift: tuple[float, float]) -> None:
    """Second method: for the path (0,0)-(L,0), the ray p + t h meets y = 0 at t = -p_y / h_y, x = p_x + t h_x;
    a conflict iff t >= 0, 0 <= x <= L and x >= the vehicle's progress clip(v, 0, L); distances are
    x - progress and t. The same scene rotated and shifted as a whole gives the same distances."""
    heading = np.array([math.cos(bearing), math.sin(bearing)])
    p = np.array(pedestrian)
    if abs(heading[1]) < 1e-3:
        return  # (nearly) parallel: the rounding of the crossing dominates
    t = -p[1] / heading[1]
    x = p[0] + t * heading[0]
    start = min(max(vehicle_x, 0.0), length)
    if min(abs(t), abs(x), abs(length - x), abs(x - start)) < 1e-6 * (1 + abs(t)):
        return  # on a boundary within rounding: either answer is right
    expected = (x - start, t) if t >= 0 and 0 <= x <= length and x >= start else (math.nan, math.nan)
    path = np.array([(0.0, 0.0), (length, 0.0)])
    vehicle = np.array([vehicle_x, 0.0])
    for frame_angle, frame_shift in ((0.0, np.zeros(2)), (angle, np.array(shift))):
        c, s = math.cos(frame_angle), math.sin(frame_angle)
        vd, pd, _ = first_conflict(_rotate(path, frame_angle, frame_shift)[None], _rotate(vehicle[None], frame_angle, frame_shift),
                                   _rotate(p[None], frame_angle, frame_shift), (heading @ np.array([[c, s], [-s, c]]))[None])
        assert (float(vd[0]), float(pd[0])) == pytest.approx(expected, abs=1e-6, nan_ok=True)
