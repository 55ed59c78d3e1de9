"""The one place a velocity command is changed: nav2's Twist times the decision's speed multiplier.

Invariants (property-tested in ``tests/test_ros_safety.py``):

- every component of the published linear velocity has the sign of nav2's and a magnitude no
  larger than nav2's: the vehicle is never made faster than commanded;
- the angular velocity is nav2's, unchanged;
- a reversing command (``linear.x < 0``) passes through unchanged (the game is about driving
  forward into a conflict; slowing a manoeuvre backwards would only lengthen it);
- a multiplier outside (0, 1] (which the decision module never produces) is treated as 1.0:
  this function never scales a command up.
"""

from __future__ import annotations

import math

from vehicle_io.messages import Twist, Vector3


def is_finite_twist(command: Twist) -> bool:
    """True when every component of ``command`` is a finite number."""
    return all(math.isfinite(v) for vector in (command.linear, command.angular) for v in (vector.x, vector.y, vector.z))


def modulate(command: Twist, speed_multiplier: float) -> Twist:
    """nav2's ``command`` with its linear velocity multiplied by ``speed_multiplier`` (see the invariants)."""
    factor = speed_multiplier if 0.0 < speed_multiplier <= 1.0 else 1.0
    if command.linear.x < 0:
        factor = 1.0
    linear = command.linear
    return Twist(
        linear=Vector3(linear.x * factor, linear.y * factor, linear.z * factor),
        angular=Vector3(command.angular.x, command.angular.y, command.angular.z),
    )
