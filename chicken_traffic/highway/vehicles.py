"""IDM traffic with Chicken speed modulation, on highway-env's IDMVehicle."""

from __future__ import annotations

from typing import Any

import numpy as np
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.controller import ControlledVehicle

from chicken_traffic.safety import clean_multiplier


def safe_multiplier(value: Any) -> float:
    """``value`` as one vehicle's speed multiplier, by the core's rule (``safety.clean_multiplier``):
    clipped to [0, 1], and 0 (stop) for anything that is not one number (NaN, None, a list, text
    that does not read as a number).

    A bad multiplier can only slow a vehicle down; a missing one stops it. (Until the core rule,
    this adapter gave such values 1.0, full speed.)
    """
    number = clean_multiplier(value)
    return float(number) if number.ndim == 0 else 0.0


def commanded_speed(vehicle: Any, period: float) -> tuple[float, float]:
    """The speed (m/s) a vehicle's own command aims for over the next ``period`` s, and the speed it
    desires (the one the game modulates): a Chicken IDM vehicle's modulated and plain target speeds;
    any other speed-controlled vehicle's target speed, twice; a vehicle driven by its acceleration
    (highway-env's ContinuousAction) the speed that acceleration reaches in the period, twice."""
    if isinstance(vehicle, ChickenIDMVehicle):
        return vehicle.target_speed * vehicle.speed_multiplier, vehicle.target_speed
    if isinstance(vehicle, ControlledVehicle):
        return vehicle.target_speed, vehicle.target_speed
    reached = max(vehicle.speed + float(vehicle.action["acceleration"]) * period, 0.0)
    return reached, reached


class ChickenIDMVehicle(IDMVehicle):
    """An IDM vehicle whose longitudinal command is modulated by a Chicken decision.

    Every frame highway-env's IDM/MOBIL computes the plain command (acceleration and steering).
    With ``speed_multiplier`` m < 1 (SLOW: 0.5) the acceleration becomes
    ``min(plain, IDM acceleration towards m * target_speed)`` in the same lane(s).

    Invariants: the applied acceleration is never above the plain IDM command of the same frame
    (the min), steering and lane choice are exactly IDM/MOBIL's, and ``speed_multiplier`` is always
    in [0, 1] whatever is assigned to it (see :func:`safe_multiplier`: not a number stops it). Lane
    changes are off by default (``enable_lane_change=False``): traffic keeps its lane through the
    crosswalk.
    """

    def __init__(self, road, position, heading: float = 0, speed: float = 0, target_lane_index=None,
                 target_speed: float | None = None, route=None, enable_lane_change: bool = False, timer: float | None = None) -> None:
        super().__init__(road, position, heading, speed, target_lane_index, target_speed, route, enable_lane_change, timer)
        self._speed_multiplier = 1.0

    @property
    def speed_multiplier(self) -> float:
        return self._speed_multiplier

    @speed_multiplier.setter
    def speed_multiplier(self, value: Any) -> None:
        self._speed_multiplier = safe_multiplier(value)

    def act(self, action: dict | str | None = None) -> None:
        """The plain IDM/MOBIL action, its acceleration lowered to the modulated IDM one when SLOW."""
        super().act(action)
        if self.crashed or self._speed_multiplier >= 1.0:
            return
        self.action["acceleration"] = min(float(self.action["acceleration"]), self._modulated_acceleration())

    def _modulated_acceleration(self) -> float:
        """IDM acceleration towards ``speed_multiplier * target_speed``, current and target lane."""
        commanded = self.target_speed
        self.target_speed = commanded * self._speed_multiplier
        try:
            lanes = {self.lane_index, self.target_lane_index}
            acceleration = min(self.acceleration(self, *self.road.neighbour_vehicles(self, lane)) for lane in lanes)
        finally:
            self.target_speed = commanded
        return float(np.clip(acceleration, -self.ACC_MAX, self.ACC_MAX))
