"""The ChickenSpeedModulator node: nav2's ``/cmd_vel`` in, ``/cmd_vel_chicken_modulated`` out.

One class for both transports (:mod:`vehicle_io.transport_cyclone`, the default, and
:mod:`vehicle_io.transport_rclpy` inside a sourced ROS 2). It wires the topics of the
configuration to :class:`vehicle_io.core.ModulatorCore`, decides every ``update_period``,
publishes the pod's GameInfo, a conflict-point Marker, a JSON status and the safety envelope's
``/diagnostics``, and records every input and output when given a recorder. A decision that brakes
or stops publishes the capped command itself first (the core's ``held``), before anything else.

Safety invariants (the core's, see :mod:`vehicle_io.core`): the published linear speed is never
larger in magnitude than nav2's command and never above the envelope's cap, a stop is the zero
Twist, else angular is untouched, reversing passes through; no callback ever lets an exception
escape into the transport's loop: a failure is logged and counted.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any, Protocol

from vehicle_io.core import DecisionRecord, ModulatorCore
from vehicle_io.messages import Detection3DArray, DiagnosticArray, GameInfo, Marker, Path, People, PoseWithCovarianceStamped, String, Twist
from vehicle_io.outputs import conflict_marker, diagnostics, game_info, status
from vehicle_io.recording import McapRecorder

log = logging.getLogger("vehicle_io")


class Transport(Protocol):
    """What the node needs from a middleware (Cyclone DDS or rclpy)."""

    name: str

    def publisher(self, topic: str, message_type: type) -> Callable[[Any], None]: ...
    def subscribe(self, topic: str, message_type: type, callback: Callable[[Any], None]) -> None: ...
    def now_ns(self) -> int: ...
    def spin(self, period_s: float, on_tick: Callable[[int], None], until_ns: int | None = None) -> None: ...
    def stop(self) -> None: ...
    def close(self) -> None: ...


OUTPUTS = {"cmd_vel_out": Twist, "game_info": GameInfo, "marker": Marker, "status": String, "diagnostics": DiagnosticArray}
"""Published topics (keys of the configuration's ``topics``) and their message types."""


class ChickenSpeedModulator:
    """The node; :meth:`run` spins it. See the module docstring for the invariants."""

    def __init__(self, transport: Transport, config: dict[str, Any], recorder: McapRecorder | None = None) -> None:
        self.transport = transport
        self.core = ModulatorCore(config)
        self.config = self.core.config
        self.recorder = recorder
        self.errors = 0
        """Exceptions caught outside the decision code (those are counted by the core)."""
        topics = self.config["topics"]
        self._publishers = {key: transport.publisher(topics[key], kind) for key, kind in OUTPUTS.items()}
        self._subscribe("pose", PoseWithCovarianceStamped, self.core.on_pose)
        self._subscribe("plan", Path, self.core.on_plan)
        if self.config["pedestrian_source"] == "people":
            self._subscribe("people", People, self.core.on_people)
        else:
            self._subscribe("detections", Detection3DArray, self.core.on_detections)
        self._subscribe("cmd_vel", Twist, lambda message, _now: self._forward(message))

    def _subscribe(self, key: str, message_type: type, handler: Callable[[Any, int], Any]) -> None:
        topic = self.config["topics"][key]

        def callback(message: Any) -> None:
            now = self.transport.now_ns()
            self._guarded(f"handle a {topic} message", handler, message, now)
            self._guarded(f"record a {topic} message", self._record, topic, message, now)

        self.transport.subscribe(topic, message_type, callback)

    def _guarded(self, what: str, function: Callable[..., Any], *args: Any) -> None:
        try:
            function(*args)
        except Exception as exc:  # noqa: BLE001 -- a bad message or a full disk must never stop the node
            self.errors += 1
            log.error("failed to %s: %s: %s", what, type(exc).__name__, exc)

    def _record(self, topic: str, message: Any, now_ns: int) -> None:
        if self.recorder is not None:
            self.recorder.write(topic, message, now_ns)

    def _publish(self, key: str, message: Any, now_ns: int) -> None:
        self._publishers[key](message)
        self._guarded(f"record a {key} message", self._record, self.config["topics"][key], message, now_ns)

    def _forward(self, command: Twist) -> None:
        modulated = self.core.on_cmd_vel(command)
        if modulated is not None:
            self._publish("cmd_vel_out", modulated, self.transport.now_ns())

    def on_tick(self, now_ns: int) -> DecisionRecord:
        """Decide for the next period; publish a brake's or a stop's command, then GameInfo, the Marker,
        the status and the diagnostics."""
        record = self.core.decide(now_ns)
        frame = self.config["map_frame"]
        lifetime = int(2 * self.config["update_period"] * 1e9)
        held = self.core.held
        outputs: dict[str, Callable[[], Any]] = {  # a brake's or stop's command first: it is the one that matters
            **({"cmd_vel_out": lambda: held} if held is not None else {}),
            "game_info": lambda: game_info(record, frame),
            "marker": lambda: conflict_marker(record, frame, lifetime),
            "status": lambda: status(record),
            "diagnostics": lambda: diagnostics(record),
        }
        for key, build in outputs.items():  # each on its own: one failing output does not hide the others
            self._guarded(f"publish {key}", lambda: self._publish(key, build(), now_ns))
        return record

    def run(self, duration_s: float | None = None) -> None:
        """Spin until ``duration_s`` has passed (None: until :meth:`stop` or Ctrl-C)."""
        until = None if duration_s is None else self.transport.now_ns() + int(duration_s * 1e9)
        self.transport.spin(self.config["update_period"], self.on_tick, until)

    def stop(self) -> None:
        self.transport.stop()
