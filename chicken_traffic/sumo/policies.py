"""Speed commands of the vehicle and pedestrian policies (safety code: it sets vehicles' speeds).

Vehicle policies: ``chicken`` (the game's FAST = desired speed, SLOW = half of it),
``sumo-default`` (no command: SUMO's own pedestrian priority), ``always-yield`` (stop before the
crossing for every approaching pedestrian: the unconditional yielding behind the Freezing Robot
Problem) and ``never-yield`` (always the desired speed). Pedestrian policies: ``chicken``,
``sumo-default`` and ``assertive`` (always walks on at full speed).

Invariants, for every input including NaN, infinite or negative numbers:
- a command is finite and within ``[0, desired]`` when ``desired`` is finite and >= 0: never
  faster than the speed it modulates; otherwise it is 0 (stop: bad input never speeds a vehicle up);
- multipliers are clipped to ``[0, 1]`` (NaN counts as 0), so a bad decision can only slow an
  agent down.
"""

from __future__ import annotations

import numpy as np

SPEED_MODE_SUMO = 31
"""SUMO's default speed mode: all checks on, including right of way at intersections."""
SPEED_MODE_NO_YIELD = 55
"""Bits 0, 1, 2, 4, 5: keep the safe gap to the leader, acceleration and deceleration limits and
red-light braking; bit 3 off and bit 5 on: disregard right of way at junctions, the only switch
(SUMO 1.28, measured) that stops a vehicle from braking for pedestrians on a crossing. It also
drops right of way against other vehicles at that junction, so it is set only while a vehicle
has a pedestrian conflict ahead."""

STOP_MARGIN_M = 1.0
"""How far before the crossing's edge an always-yield vehicle aims to stand."""


def _clean_desired(desired: np.ndarray) -> np.ndarray:
    desired = np.asarray(desired, dtype=float)
    return np.where(np.isfinite(desired) & (desired >= 0), desired, 0.0)


def modulated_speed(desired: np.ndarray, multiplier: np.ndarray) -> np.ndarray:
    """``desired * multiplier`` with the multiplier clipped to [0, 1] (NaN: 0); never above desired."""
    multiplier = np.asarray(multiplier, dtype=float)
    multiplier = np.clip(np.where(np.isnan(multiplier), 0.0, multiplier), 0.0, 1.0)
    return _clean_desired(desired) * multiplier


def yielding_speed(desired: np.ndarray, distance_to_crossing: np.ndarray, decel: float) -> np.ndarray:
    """The speed from which braking at ``decel`` stops ``STOP_MARGIN_M`` before the crossing.

    Capped at desired. A vehicle whose front is already on the crossing (negative distance)
    clears it at the desired speed rather than stopping on it. NaN distances stop.
    """
    desired = _clean_desired(desired)
    distance = np.asarray(distance_to_crossing, dtype=float)
    decel = min(float(decel), 1e6) if np.isfinite(decel) and decel > 0 else 0.0
    room = np.clip(np.where(np.isfinite(distance), distance - STOP_MARGIN_M, 0.0), 0.0, 1e9)  # clipped: no overflow
    return np.where(np.isfinite(distance) & (distance < 0), desired, np.minimum(desired, np.sqrt(2.0 * decel * room)))
