"""Plane geometry of a vehicle path across a crossing: where a body overlaps it, along each one's path.

A vehicle's body is the rectangle of its width around the straight chord from its back (a vehicle
length behind its front along its path) to its front, as SUMO's own collision check has it; on a turn
its inner side cuts the curve, as a real car's rear wheels do. On a straight road across a square crossing this gives the
crossing's width along the vehicle's path and the vehicle's width along the person's; on a turn
that meets the crossing at a slant both are longer, which is what a turning car needs to stop for.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

SAMPLE_M = 0.1
"""Spacing (m) of the stations sampled along a path; every extent is widened by one spacing."""


def arc_lengths(polyline: np.ndarray) -> np.ndarray:
    """Arc length (m) of every point of a polyline ((N, 2) array) from its first."""
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(polyline, axis=0).T))])


def points_at(polyline: np.ndarray, stations: np.ndarray, at: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points at arc lengths ``at`` along ``polyline`` (its ``stations``), extended straight beyond its
    ends, and the unit direction of the segment each lies on: arrays (K, 2) and (K, 2)."""
    at = np.atleast_1d(np.asarray(at, dtype=float))
    steps = np.diff(polyline, axis=0)
    lengths = np.maximum(np.hypot(*steps.T), 1e-12)
    segment = np.clip(np.searchsorted(stations, at, side="right") - 1, 0, len(steps) - 1)
    direction = steps[segment] / lengths[segment, None]
    return polyline[segment] + direction * (at - stations[segment])[:, None], direction


class Polylines:
    """Many polylines laid end to end in one array, so that :func:`points_at` of each at many arc
    lengths is one numpy step: a global arc length (each line's own plus the lengths of the lines
    before it, and 1 m between) finds the segment, clipped to the line's own, and the line's own
    arc length places the point, exactly as :func:`points_at` of that line alone."""

    def __init__(self) -> None:
        self._index: dict[int, int] = {}
        self._lines: list[np.ndarray] = []  # kept: a line's id stays its own
        self._own_stations: list[np.ndarray] = []
        self._built = 0

    def index(self, polyline: np.ndarray) -> int:
        """The number of ``polyline`` ((N, 2), N >= 2) in this table, entered on first use."""
        key = id(polyline)
        if key not in self._index:
            self._index[key] = len(self._lines)
            self._lines.append(polyline)
            self._own_stations.append(arc_lengths(polyline))
        return self._index[key]

    def _build(self) -> None:
        counts = np.array([len(line) for line in self._lines])
        self._points, self._stations = np.concatenate(self._lines), np.concatenate(self._own_stations)
        self._first_segment = np.concatenate([[0], np.cumsum(counts)[:-1]])
        self._last_segment = self._first_segment + counts - 2
        self._base = np.concatenate([[0.0], np.cumsum([own[-1] + 1.0 for own in self._own_stations])[:-1]])
        self._global = self._stations + np.repeat(self._base, counts)
        steps = np.diff(self._points, axis=0)
        self._directions = steps / np.maximum(np.hypot(*steps.T), 1e-12)[:, None]
        self._built = len(self._lines)

    def points_at(self, lines: np.ndarray, at: np.ndarray) -> np.ndarray:
        """Points ((K, 2)) at arc lengths ``at`` along the lines numbered ``lines``, extended straight
        beyond their ends."""
        if self._built != len(self._lines):
            self._build()
        lines, at = np.asarray(lines, dtype=np.int64), np.asarray(at, dtype=float)
        segment = np.searchsorted(self._global, at + self._base[lines], side="right") - 1
        segment = np.clip(segment, self._first_segment[lines], self._last_segment[lines])
        return self._points[segment] + self._directions[segment] * (at - self._stations[segment])[:, None]


def point_segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance from points ``p`` to segments ``a``-``b`` (arrays (..., 2), broadcast)."""
    ab, ap = b - a, p - a
    t = np.clip(np.sum(ap * ab, axis=-1) / np.maximum(np.sum(ab * ab, axis=-1), 1e-24), 0.0, 1.0)
    return np.hypot(*np.moveaxis(ap - t[..., None] * ab, -1, 0))


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def segment_distance(p0: np.ndarray, p1: np.ndarray, q0: np.ndarray, q1: np.ndarray) -> np.ndarray:
    """Distance between segments ``p0``-``p1`` and ``q0``-``q1`` (arrays (..., 2), broadcast): 0 where
    they cross, else the least distance from an end of one to the other."""
    ends = np.minimum(np.minimum(point_segment_distance(p0, q0, q1), point_segment_distance(p1, q0, q1)),
                      np.minimum(point_segment_distance(q0, p0, p1), point_segment_distance(q1, p0, p1)))
    r, s = p1 - p0, q1 - q0
    crossing = ((_cross(r, q0 - p0) * _cross(r, q1 - p0) < 0) & (_cross(s, p0 - q0) * _cross(s, p1 - q0) < 0))
    return np.where(crossing, 0.0, ends)


def polyline_distance(a: np.ndarray, b: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Least distance from each segment ``a[i]``-``b[i]`` ((K, 2) arrays) to a polyline ((N, 2))."""
    return segment_distance(a[:, None], b[:, None], polyline[None, :-1], polyline[None, 1:]).min(axis=1)


def _extent(touches, centre: float, span: tuple[float, float]) -> tuple[float, float]:
    """The interval around ``centre`` (within ``span``) where ``touches(stations) -> bool array`` holds:
    sampled every :data:`SAMPLE_M`, its two edges then resampled to a millimetre."""
    at = np.concatenate([[span[0]], np.arange(centre, span[0], -SAMPLE_M)[::-1], np.arange(centre, span[1], SAMPLE_M)[1:], [span[1]]])
    hit = touches(at)
    if not hit.any():
        return centre, centre
    inside = np.flatnonzero(hit)
    first = last = int(inside[np.argmin(np.abs(at[inside] - centre))])
    while first > 0 and hit[first - 1]:
        first -= 1
    while last + 1 < len(hit) and hit[last + 1]:
        last += 1

    def edge(inside: float, outside: float) -> float:
        """The last station from ``inside`` toward ``outside`` that still touches, to a millimetre."""
        fine = np.linspace(inside, outside, max(2, int(abs(outside - inside) / 1e-3) + 1))
        return float(fine[np.argmin(touches(fine))] - (fine[1] - fine[0]))

    low = edge(at[first], at[first - 1]) if first > 0 else at[first]
    high = edge(at[last], at[last + 1]) if last + 1 < len(at) else at[last]
    return float(low), float(high)


@dataclass(frozen=True, eq=False)
class CrossingPath:
    """One vehicle path through a junction (approach lane, internal lanes, exit lane) and one crossing
    on it, as polylines; its conflict point is where the path's centre line crosses the crossing's."""

    path: np.ndarray
    """(N, 2): the vehicle path's centre line."""
    crossing: np.ndarray
    """(M, 2): the crossing's centre line, from its first point to its last."""
    crossing_half_width: float
    station: float
    """Arc length of the conflict point along ``path``."""
    name: str = ""
    """What identifies it in its net (approach lane, exit lane, crossing): a key for cached extents."""

    @cached_property
    def path_stations(self) -> np.ndarray:
        return arc_lengths(self.path)

    def crossing_station(self) -> float:
        """Arc length of the conflict point along ``crossing``."""
        point, _ = points_at(self.path, self.path_stations, np.array([self.station]))
        stations = arc_lengths(self.crossing)
        distances = point_segment_distance(point, self.crossing[:-1], self.crossing[1:])
        segment = int(np.argmin(distances))
        start, step = self.crossing[segment], self.crossing[segment + 1] - self.crossing[segment]
        along = float(np.dot(point[0] - start, step) / max(float(np.dot(step, step)), 1e-24))
        return float(stations[segment] + np.clip(along, 0.0, 1.0) * np.hypot(*step))


def body_edges(geometry: CrossingPath, fronts: np.ndarray, length: float, half_width: float) -> tuple[np.ndarray, np.ndarray]:
    """The four edges of the vehicle's body with its front at each arc length of ``fronts``: the
    rectangle of ``half_width`` each side of the chord from its back (``length`` behind along the
    path, which continues straight before its start) to its front, as SUMO's collision check has it.
    Returns the edges' ends, arrays (4 K, 2) and (4 K, 2)."""
    stations = geometry.path_stations
    front, _ = points_at(geometry.path, stations, fronts)
    back, _ = points_at(geometry.path, stations, fronts - length)
    axis = (front - back) / np.maximum(np.hypot(*(front - back).T), 1e-12)[:, None]
    side = np.stack([-axis[:, 1], axis[:, 0]], axis=1) * half_width
    corners = [front + side, front - side, back - side, back + side]
    return np.concatenate(corners), np.concatenate(corners[1:] + corners[:1])


def zone_extent(geometry: CrossingPath, length: float, half_width: float, reach: float,
                window_m: float = 20.0) -> tuple[float, float]:
    """How far before and after the conflict point, along the vehicle's path, its front is when its
    body (:func:`body_edges`) first and last touches the crossing widened by ``reach`` (a person's
    radius): comes within the crossing's half width plus ``reach`` of its centre line."""
    def touches(at: np.ndarray) -> np.ndarray:
        a, b = body_edges(geometry, at, length, half_width)
        return polyline_distance(a, b, geometry.crossing).reshape(4, -1).min(axis=0) <= geometry.crossing_half_width + reach

    low, high = _extent(touches, geometry.station, (geometry.station - window_m, geometry.station + length + window_m))
    return geometry.station - low, high - geometry.station


def band_extent(geometry: CrossingPath, length: float, half_width: float, reach: float, beyond_m: float = 0.0) -> tuple[float, float]:
    """Where the vehicle's body sweeps the crossing, as arc lengths along the crossing from the conflict
    point (negative toward its first point), within the crossing's ends: the stations whose
    cross-section (the crossing's whole width, so that it holds for a person anywhere on it) comes
    within ``reach`` (a person's radius and a margin) of the body anywhere on its way across
    (:func:`zone_extent`, sampled every 0.25 m).

    ``beyond_m``: how far the crossing's line is followed beyond its ends (straight), where a person is
    on the footway or a corner's walking area. A tight turn's body can cut a corner there (with
    ``reach`` the person's radius: where the body itself reaches). The band itself stops at the ends:
    counting people who wait on a corner as in it made cars brake on the crossing and stand there for
    them (grid, seeds 0-5: SUMO's contacts tripled, 18 to 53 a run)."""
    before, after = zone_extent(geometry, length, half_width, reach)
    fronts = np.arange(geometry.station - before, geometry.station + after + 0.25, 0.25)
    a, b = body_edges(geometry, fronts, length, half_width)
    segments = np.stack([a, b], axis=1)  # (4 K, 2, 2)
    stations = arc_lengths(geometry.crossing)
    conflict = geometry.crossing_station()

    def touches(at: np.ndarray) -> np.ndarray:
        centre, direction = points_at(geometry.crossing, stations, at)
        normal = np.stack([-direction[:, 1], direction[:, 0]], axis=1) * geometry.crossing_half_width
        gaps = segment_distance((centre - normal)[:, None], (centre + normal)[:, None], segments[None, :, 0], segments[None, :, 1])
        return gaps.min(axis=1) <= reach

    low, high = _extent(touches, conflict, (-beyond_m, float(stations[-1]) + beyond_m))
    return low - conflict, high - conflict
