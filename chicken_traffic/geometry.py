"""Conflict-point geometry for many (vehicle path, pedestrian ray) pairs at once.

The vehicle follows a planned polyline (curved in general) and may be slightly off it: its
progress is the arc length of its closest point on the path. The pedestrian is predicted to walk
straight along its current heading. The conflict point is the first crossing of that ray with
the part of the path ahead of the vehicle, first meaning the smallest arc length along the path.
"""

from __future__ import annotations

import numpy as np

PARALLEL_TOLERANCE = 1e-9
"""|sin| of the angle below which a path segment counts as parallel to the pedestrian's heading."""


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def path_progress(paths: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Arc length along each path of the path point closest to each point.

    ``paths`` (K, M, 2), ``points`` (K, 2). Returns ``(progress (K,), segment_start_arc (K, M-1))``.
    Zero-length segments (repeated points, used to pad paths to one length) are skipped.
    """
    start, delta = paths[:, :-1], np.diff(paths, axis=1)
    length_sq = np.einsum("kmi,kmi->km", delta, delta)
    length = np.sqrt(length_sq)
    segment_start_arc = np.concatenate([np.zeros((len(paths), 1)), np.cumsum(length, axis=1)[:, :-1]], axis=1)

    real = length_sq > 0
    to_point = points[:, None, :] - start
    fraction = np.clip(np.einsum("kmi,kmi->km", to_point, delta) / np.where(real, length_sq, 1.0), 0.0, 1.0)
    offset = to_point - fraction[..., None] * delta
    distance_sq = np.where(real, np.einsum("kmi,kmi->km", offset, offset), np.inf)
    closest = np.argmin(distance_sq, axis=1)
    rows = np.arange(len(paths))
    progress = segment_start_arc[rows, closest] + fraction[rows, closest] * length[rows, closest]
    return progress, segment_start_arc


def first_conflict(
    paths: np.ndarray, vehicle_xy: np.ndarray, pedestrian_xy: np.ndarray, heading: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """First crossing ahead of the vehicle of each pedestrian ray with its vehicle's path.

    ``paths`` (K, M, 2) polylines, ``vehicle_xy`` and ``pedestrian_xy`` (K, 2), ``heading``
    (K, 2) unit vectors. Solving ``pedestrian + t * heading = start + u * delta`` for each
    segment with the 2D cross product: ``t = (start - pedestrian) x delta / (heading x delta)``,
    ``u = (start - pedestrian) x heading / (heading x delta)``; a crossing needs ``t >= 0`` (in
    front of the pedestrian), ``0 <= u <= 1`` (on the segment) and an arc length not behind
    the vehicle's progress.

    Returns ``(vehicle_distance, pedestrian_distance, conflict_xy)`` in metres, shapes (K,),
    (K,), (K, 2), NaN where there is no such crossing (walking away, parallel, behind the
    vehicle, beyond the path's end).
    """
    progress, segment_start_arc = path_progress(paths, vehicle_xy)
    start, delta = paths[:, :-1], np.diff(paths, axis=1)
    length = np.hypot(delta[..., 0], delta[..., 1])

    denominator = _cross(heading[:, None, :], delta)
    crossing = np.abs(denominator) > PARALLEL_TOLERANCE * length  # also rules out zero-length segments
    safe = np.where(crossing, denominator, 1.0)
    to_start = start - pedestrian_xy[:, None, :]
    t = _cross(to_start, delta) / safe
    u = _cross(to_start, heading[:, None, :]) / safe
    arc = segment_start_arc + np.clip(u, 0.0, 1.0) * length
    crossing &= (t >= 0) & (u >= 0) & (u <= 1) & (arc >= progress[:, None])

    arc_ahead = np.where(crossing, arc, np.inf)
    first = np.argmin(arc_ahead, axis=1)
    rows = np.arange(len(paths))
    found = np.isfinite(arc_ahead[rows, first])
    vehicle_distance = np.where(found, arc_ahead[rows, first] - progress, np.nan)
    pedestrian_distance = np.where(found, t[rows, first], np.nan)
    conflict_xy = np.where(found[:, None], pedestrian_xy + pedestrian_distance[:, None] * heading, np.nan)
    return vehicle_distance, pedestrian_distance, conflict_xy
