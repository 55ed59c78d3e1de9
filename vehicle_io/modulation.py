"""The one place a velocity command is changed: nav2's Twist times the decision's speed multiplier, under the envelope's cap.

Invariants (property-tested in ``tests/test_ros_safety.py`` and ``tests/test_ros_envelope.py``):

- every component of the published linear velocity has the sign of nav2's and a magnitude no
  larger than nav2's: the vehicle is never made faster than commanded;
- the multiplier is made safe by the core's one rule (:func:`chicken_traffic.safety.clean_multiplier`):
  clipped to [0, 1], and anything that is not a number stops (0); this function never scales a
  command up;
- the linear speed (the norm of ``linear``) is at most ``speed_cap`` (m/s; not a number or negative:
  0, a stop);
- a stop (a factor or a cap of 0) publishes the zero Twist, angular included, as nav2's collision
  monitor stops: a pod held for a pedestrian does not turn on the spot either; otherwise the
  angular velocity is nav2's, unchanged;
- a reversing command (``linear.x < 0``) passes through unchanged (the game and the envelope are
  about driving forward into a conflict; slowing a manoeuvre backwards would only lengthen it).
"""

from __future__ import annotations

import math

from chicken_traffic.safety import clean_multiplier
from vehicle_io.messages import Twist, Vector3


def is_finite_twist(command: Twist) -> bool:
    """True when every component of ``command`` is a finite number."""
    return all(math.isfinite(v) for vector in (command.linear, command.angular) for v in (vector.x, vector.y, vector.z))


def forward_speed(command: Twist) -> float:
    """The linear speed (m/s) ``command`` drives forward at: the norm of ``linear``, 0 when reversing."""
    linear = command.linear
    return math.hypot(linear.x, linear.y, linear.z) if linear.x >= 0 else 0.0


def modulate(command: Twist, speed_multiplier: float, speed_cap: float = math.inf) -> Twist:
    """nav2's ``command`` with its linear velocity multiplied by ``speed_multiplier`` and held to
    ``speed_cap`` (see the invariants)."""
    linear, angular = command.linear, command.angular
    if linear.x < 0:
        return Twist(Vector3(linear.x, linear.y, linear.z), Vector3(angular.x, angular.y, angular.z))
    # the core's rule; a number already in [0, 1] is what it returns, so it skips numpy, whose calls let the
    # recorder's thread take the GIL mid-command (take to publish 0.02 -> 0.09 ms, benchmarks/bench_ros.py)
    valid = isinstance(speed_multiplier, float) and 0.0 <= speed_multiplier <= 1.0
    factor = speed_multiplier if valid else float(clean_multiplier(speed_multiplier))
    cap = speed_cap if speed_cap >= 0 else 0.0  # NaN compares False: a stop
    speed = forward_speed(command)
    if speed * factor > cap:
        factor = cap / speed
    if factor == 0 or cap == 0:
        return Twist()
    return Twist(Vector3(linear.x * factor, linear.y * factor, linear.z * factor), Vector3(angular.x, angular.y, angular.z))
