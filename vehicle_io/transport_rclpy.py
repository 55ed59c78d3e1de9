"""The transport inside a sourced ROS 2: rclpy, exchanging serialized CDR with the same message classes.

Untested here: ROS 2 is not installable on the project's machines, so nothing in the test suite
runs this module. It is kept to the bare minimum: subscriptions take raw CDR (``raw=True``) that
:mod:`vehicle_io.messages` decodes, publishers send the bytes those classes encode, so the node
and its tested message code are the same under both transports. ``pod2_msgs`` must be built in the
workspace for ``/chicken_game_info``.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from vehicle_io.messages import ros_type_name


class RclpyTransport:
    """Publishers, subscriptions and one timer on an rclpy node named ``chicken_speed_modulator``."""

    name = "rclpy"

    def __init__(self, domain_id: int | None = None) -> None:
        import rclpy
        from rclpy.qos import QoSProfile
        from rosidl_runtime_py.utilities import get_message

        self._rclpy = rclpy
        self._get_message = get_message
        rclpy.init(domain_id=domain_id) if domain_id is not None else rclpy.init()
        self.node = rclpy.create_node("chicken_speed_modulator")
        self._qos = QoSProfile(depth=10)  # reliable, volatile, keep last 10: ROS 2's default

    def publisher(self, topic: str, message_type: type) -> Callable[[Any], None]:
        publisher = self.node.create_publisher(self._get_message(ros_type_name(message_type)), topic, self._qos)
        return lambda message: publisher.publish(message.serialize())

    def subscribe(self, topic: str, message_type: type, callback: Callable[[Any], None]) -> None:
        ros_type = self._get_message(ros_type_name(message_type))
        self.node.create_subscription(ros_type, topic, lambda data: callback(message_type.deserialize(data)), self._qos, raw=True)

    def publisher_types(self, topic: str) -> list[str]:
        """The types of the other nodes' publishers on ``topic``, from the ROS graph (rmw's discovery)."""
        own = (self.node.get_name(), self.node.get_namespace())
        return [info.topic_type for info in self.node.get_publishers_info_by_topic(topic) if (info.node_name, info.node_namespace) != own]

    @staticmethod
    def now_ns() -> int:
        return time.time_ns()

    def spin(self, period_s: float, on_tick: Callable[[int], None], duration_s: float | None = None) -> None:
        from rclpy.clock import Clock, ClockType

        # the tick on the steady clock, as the Cyclone transport's: a step of the wall clock must not stop it
        self.node.create_timer(period_s, lambda: on_tick(self.now_ns()), clock=Clock(clock_type=ClockType.STEADY_TIME))
        until = None if duration_s is None else time.monotonic() + duration_s
        self._stopped = False
        while self._rclpy.ok() and not self._stopped and (until is None or time.monotonic() < until):
            self._rclpy.spin_once(self.node, timeout_sec=0.1)

    def stop(self) -> None:
        self._stopped = True

    def close(self) -> None:
        self.node.destroy_node()
        self._rclpy.shutdown()
