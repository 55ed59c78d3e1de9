"""A pedestrian on the crosswalk: a highway-env RoadObject that walks straight across the road."""

from __future__ import annotations

import math

import numpy as np
from highway_env.vehicle.objects import RoadObject


class Pedestrian(RoadObject):
    """Walks along ``heading`` (+-pi/2: across the road) at ``fast_speed * speed_multiplier``.

    Solid and collidable: highway-env's collision check crashes a vehicle that touches it. A
    crashed pedestrian stands still. ``speed_multiplier`` is set by the game every decision period.
    """

    LENGTH = 0.8
    WIDTH = 0.8

    def __init__(self, road, position, heading: float, fast_speed: float) -> None:
        super().__init__(road, position, heading, fast_speed)
        self.fast_speed = fast_speed
        self.speed_multiplier = 1.0

    @property
    def walking_sign(self) -> float:
        """+1 when walking towards +y, -1 towards -y."""
        return 1.0 if math.sin(self.heading) > 0 else -1.0

    def step(self, dt: float) -> None:
        """Advance ``dt`` seconds at the current (modulated) speed; stand still once crashed."""
        self.speed = 0.0 if self.crashed else self.fast_speed * self.speed_multiplier
        self.position = self.position + self.velocity * dt

    def to_dict(self, origin_vehicle=None, observe_intentions: bool = True) -> dict:
        """The kinematics row, with the same keys as a highway-env Vehicle's (velocity included)."""
        vx, vy = self.velocity
        row = {"presence": 1, "x": self.position[0], "y": self.position[1], "vx": vx, "vy": vy,
               "heading": self.heading, "cos_h": np.cos(self.heading), "sin_h": np.sin(self.heading),
               "cos_d": 0.0, "sin_d": 0.0, "long_off": 0.0, "lat_off": 0.0, "ang_off": 0.0}
        if origin_vehicle:
            origin = origin_vehicle.to_dict()
            for key in ("x", "y", "vx", "vy"):
                row[key] -= origin[key]
        return row
