"""Where a vehicle body overlaps a crossing, along each path: hand-worked straight and slanted cases."""

import math
from pathlib import Path

import numpy as np
import pytest

from chicken_traffic.sumo.conflicts import Conflict, ConflictMap
from chicken_traffic.sumo.geometry import CrossingPath, Polylines, arc_lengths, band_extent, points_at, segment_distance, zone_extent
from chicken_traffic.sumo.pairing import PairFinder
from chicken_traffic.sumo.scenario import load_scenario

W, R, H, L = 2.0, 0.24, 0.9, 4.5  # the crossing's half width, a person's radius, half a car's width, its length


def crossing_at(angle_deg: float) -> CrossingPath:
    """A 40 m straight path east along y = 0 through the origin; a 30 m crossing through the origin at
    ``angle_deg`` to the path (90: square to it); the conflict point 20 m along the path."""
    a = math.radians(angle_deg)
    path = np.array([[-20.0, 0.0], [20.0, 0.0]])
    crossing = np.array([[-15 * math.cos(a), -15 * math.sin(a)], [15 * math.cos(a), 15 * math.sin(a)]])
    return CrossingPath(path, crossing, W, 20.0)


def test_square_to_the_road_the_zone_is_the_crossings_width_and_the_band_the_cars():
    # the front touches W + R before the centre line; the back leaves W + R after it, a car length later
    assert zone_extent(crossing_at(90), L, H, R) == pytest.approx((W + R, W + R + L), abs=2e-3)
    assert band_extent(crossing_at(90), L, H, R + 0.7) == pytest.approx((-(H + R + 0.7), H + R + 0.7), abs=2e-3)


def test_at_a_slant_both_stretch_as_the_trigonometry_says():
    # path at 45 degrees to the crossing: the front cross-section (H each side) first comes within W + R
    # of the crossing's centre line at |s| sin 45 - H cos 45 = W + R, so |s| = (W + R) / sin 45 + H
    # (the back corner leaves as far beyond it, a car length later)
    zone = (W + R) / math.sin(math.pi / 4) + H
    assert zone_extent(crossing_at(45), L, H, R) == pytest.approx((zone, zone + L), abs=2e-3)
    # a crossing cross-section (W each side) at t comes within the reach of the body's side (H off the
    # path) at |t| sin 45 - W cos 45 - H
    reach = R + 0.7
    band = (reach + H + W * math.cos(math.pi / 4)) / math.sin(math.pi / 4)
    assert band_extent(crossing_at(45), L, H, reach) == pytest.approx((-band, band), abs=2e-3)


def _brute_force_band(path: np.ndarray, crossing: np.ndarray, reach: float) -> tuple[float, float]:
    """The band by a second method: every body position 2 cm apart, every point of the crossing on a 2 cm
    grid, the point-to-rectangle gap in the body's own axes (as ``metrics.separation`` measures it).

    Only the positions whose body centre is within hypot(L / 2, H) + reach + W of a cross-section's centre are
    measured against it: every point of the body is within hypot(L / 2, H) of its centre and every point of the
    cross-section within W of its own, so no other position comes within ``reach`` (the same band, without the ~2,700
    positions of the whole 55 m path at each of the 600 cross-sections). The first and the last swept
    cross-section are found scanning in from either end."""
    stations = arc_lengths(path)
    fronts = np.arange(0.0, stations[-1], 0.02)
    front, _ = points_at(path, stations, fronts)
    back, _ = points_at(path, stations, fronts - L)
    axis = (front - back) / np.hypot(*(front - back).T)[:, None]
    middle = front - axis * (L / 2)
    start, end = crossing
    along_crossing = (end - start) / np.hypot(*(end - start))
    across_crossing = np.array([-along_crossing[1], along_crossing[0]])

    def swept(t: float) -> bool:
        centre = start + t * along_crossing
        near = np.hypot(*(middle - centre).T) <= math.hypot(L / 2, H) + reach + W + 1e-9
        points = centre + np.arange(-W, W + 1e-9, 0.02)[:, None] * across_crossing
        body, direction = front[near][None], axis[near][None]
        offset = points[:, None] - body
        ahead = np.sum(offset * direction, axis=-1)
        side = offset[..., 0] * direction[..., 1] - offset[..., 1] * direction[..., 0]
        gap = np.hypot(np.maximum(ahead, 0) + np.maximum(-L - ahead, 0), np.maximum(np.abs(side) - H, 0))
        return bool((gap <= reach).any())

    sections = np.arange(0.0, np.hypot(*(end - start)), 0.02)
    return next(t for t in sections if swept(t)), next(t for t in sections[::-1] if swept(t))


def test_on_a_turn_the_band_is_where_the_turning_body_sweeps():
    # a tight right turn (a quarter circle of radius 6 m) onto an exit road with a crossing 1 m after it
    arc = [(6 * math.sin(a), 6 * math.cos(a) - 6) for a in np.linspace(0, math.pi / 2, 60)]
    path = np.array([(-20.0, 0.0), *arc, (6.0, -26.0)])
    crossing = np.array([[0.0, -7.0], [12.0, -7.0]])
    geometry = CrossingPath(path, crossing, W, float(arc_lengths(path)[60] + 1.0))
    low, high = band_extent(geometry, L, H, R + 0.7)
    first, last = _brute_force_band(path, crossing, R + 0.7)
    assert (low, high) == pytest.approx((first - 6.0, last - 6.0), abs=0.05)  # the conflict point is at x = 6
    assert -low > H + R + 0.7 + 0.3  # the body's inner side sweeps further in than its half width from the path


def test_the_band_stops_at_the_crossings_ends():
    # the crossing begins 1 m before the lane's centre line: the band (1.84 m each side) is cut there
    crossing = np.array([[0.0, -1.0], [0.0, 6.0]])
    geometry = CrossingPath(np.array([[-20.0, 0.0], [20.0, 0.0]]), crossing, W, 20.0)
    assert band_extent(geometry, L, H, R + 0.7) == pytest.approx((-1.0, H + R + 0.7), abs=2e-3)


def test_segment_distance_is_zero_across_and_the_gap_between_ends_otherwise():
    o = np.array([0.0, 0.0])
    assert segment_distance(o, np.array([2.0, 0.0]), np.array([1.0, -1.0]), np.array([1.0, 1.0])) == 0.0
    assert segment_distance(o, np.array([2.0, 0.0]), np.array([3.0, 4.0]), np.array([3.0, 9.0])) == pytest.approx(math.hypot(1, 4))


def test_points_beyond_a_polyline_continue_straight():
    line = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]])
    points, direction = points_at(line, arc_lengths(line), np.array([-1.0, 4.0, 9.0]))
    assert points == pytest.approx(np.array([[-1.0, 0.0], [3.0, 1.0], [3.0, 6.0]]))
    assert direction == pytest.approx(np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 1.0]]))


@pytest.mark.parametrize("apart, merged", [(9.9, True), (10.1, False)])
def test_crossings_a_car_cannot_stand_between_are_one_zone(apart, merged):
    """Two square 4 m crossings `apart` m along a straight path: a 4.5 m car's back leaves the first
    2.24 + 4.5 m after its centre line, and it stops 1 m (the stop margin) before the second's zone,
    2.24 m before that one's centre: it fits between them when apart >= 2.24 + 4.5 + 1 + 2.24 = 9.98 m."""
    scenario = load_scenario(Path(__file__).resolve().parents[1] / "scenarios" / "crosswalk.toml")
    path = np.array([[0.0, 0.0], [60.0, 0.0]])
    first, second = (CrossingPath(path, np.array([[x, -5.0], [x, 5.0]]), W, x) for x in (20.0, 20.0 + apart))
    conflicts = [Conflict(name, 0.0, (0.0, 0.0), geometry=g, on_path=(first, second))
                 for name, g in (("c1", first), ("c2", second))]
    finder = PairFinder(ConflictMap(), scenario)
    (before_1, after_1, *_), (before_2, after_2, *_) = (finder.extents(c) for c in conflicts)
    if merged:  # the first's zone runs to the second's end, the second's from the first's start
        assert (before_1, after_1) == pytest.approx((W + R, apart + W + R + L), abs=3e-3)
        assert (before_2, after_2) == pytest.approx((apart + W + R, W + R + L), abs=3e-3)
    else:
        assert (before_1, after_1) == pytest.approx((W + R, W + R + L), abs=3e-3)
        assert (before_2, after_2) == pytest.approx((W + R, W + R + L), abs=3e-3)


def test_polylines_place_points_as_points_at_does_on_each_line_alone():
    """A second method, line by line, including arc lengths before the start and past the end (the
    straight extensions) and lines met in any order."""
    rng = np.random.default_rng(5)
    lines = [np.cumsum(rng.normal(0, 4, (n, 2)), axis=0) for n in (2, 3, 7, 12)]
    table = Polylines()
    assert [table.index(line) for line in (lines[2], lines[0])] == [0, 1]
    order = rng.integers(0, len(lines), 200)
    at = np.array([rng.uniform(-20, arc_lengths(lines[k])[-1] + 20) for k in order])
    numbers = np.array([table.index(lines[k]) for k in order])
    assert table.index(lines[2]) == 0 and len({table.index(line) for line in lines}) == 4
    expected = np.array([points_at(lines[k], arc_lengths(lines[k]), [a])[0][0] for k, a in zip(order, at)])
    np.testing.assert_allclose(table.points_at(numbers, at), expected, rtol=0, atol=1e-9)
    # a straight line: 3 m before its start and 2 m past its end, by hand
    straight = np.array([[0.0, 0.0], [10.0, 0.0]])
    np.testing.assert_allclose(table.points_at([table.index(straight)] * 2, [-3.0, 12.0]), [[-3.0, 0.0], [12.0, 0.0]])

