"""The ChickenSpeedModulator node: nav2's ``/cmd_vel`` in, ``/cmd_vel_chicken_modulated`` out.

One class for both transports (:mod:`vehicle_io.transport_cyclone`, the default, and
:mod:`vehicle_io.transport_rclpy` inside a sourced ROS 2). It wires the topics of the
configuration to :class:`vehicle_io.core.ModulatorCore`, decides every ``update_period``,
publishes the pod's GameInfo, a conflict-point Marker, a JSON status and the safety envelope's
``/diagnostics``, and records every input and output when given a recorder. A decision that brakes
or stops publishes the capped command itself first (the core's ``held``), before anything else.

Safety invariants (the core's, see :mod:`vehicle_io.core`): the published linear speed is never
larger in magnitude than nav2's command and never above the envelope's cap, a stop is the zero
Twist, else angular is untouched, reversing passes through; a missing or stale input, or nav2
silent, is a stop; no callback ever lets an exception escape into the transport's loop: a failure
is logged and counted.

The decision tick is scheduled on the monotonic clock (a wall clock stepped back or forward does
not stop or rush it); the messages' stamps and the recording keep the node's ROS (wall) clock.
A :class:`TickWatchdog` thread watches the tick: no tick for ``watchdog_timeout`` and, every
``update_period`` until the tick runs again, it publishes the zero Twist and an ERROR on
``/diagnostics``, and every nav2 command meanwhile is answered with the zero Twist: a decision
that stopped coming never goes on driving the pod.

Type mismatches are loud: a :class:`TopicMonitor` compares, at every decision, the type of every
publisher discovery reports on a subscribed topic with the node's (on DDS the two never match, and
the node would hear nothing there without a word), and ERRORs once per problem, in the status's
``topics`` and on ``/diagnostics``; so does a subscribed topic without a publisher of its type
``discovery_timeout`` after start-up.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Any, Protocol

from vehicle_io.core import DecisionRecord, ModulatorCore
from vehicle_io.messages import DiagnosticArray, GameInfo, Marker, String, Twist, ros_type_name
from vehicle_io.outputs import conflict_marker, diagnostics, game_info, stalled_tick, status
from vehicle_io.recording import McapRecorder

log = logging.getLogger("vehicle_io")


class Transport(Protocol):
    """What the node needs from a middleware (Cyclone DDS or rclpy)."""

    name: str

    def publisher(self, topic: str, message_type: type) -> Callable[[Any], None]: ...
    def subscribe(self, topic: str, message_type: type, callback: Callable[[Any], None]) -> None: ...
    def publisher_types(self, topic: str) -> list[str]:
        """The ROS 2 type names (``pkg/msg/Name``) of the other participants' publishers on ``topic`` now, one per publisher."""
    def now_ns(self) -> int: ...
    def spin(self, period_s: float, on_tick: Callable[[int], None], duration_s: float | None = None) -> None: ...
    def stop(self) -> None: ...
    def close(self) -> None: ...


class TickWatchdog:
    """Watches a periodic tick from its own thread, on the monotonic clock.

    Invariant: once ``beat`` has not been called for ``timeout_s``, ``stalled`` is True and
    ``on_stall(stalled_s)`` is called every ``poll_s`` until the next ``beat``; each such stretch
    counts once in ``stalls`` and is logged once.
    """

    def __init__(self, timeout_s: float, poll_s: float, on_stall: Callable[[float], None]) -> None:
        self.timeout_ns = int(timeout_s * 1e9)
        self.poll_s = poll_s
        self.on_stall = on_stall
        self.stalls = 0
        self.stalled = False
        self._last_ns = time.monotonic_ns()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def beat(self) -> None:
        """The tick ran."""
        self._last_ns = time.monotonic_ns()
        if self.stalled:
            self.stalled = False
            log.warning("decision tick running again")

    def start(self) -> None:
        self._stop.clear()
        self._last_ns = time.monotonic_ns()
        self._thread = threading.Thread(target=self._watch, name="tick-watchdog", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()

    def _watch(self) -> None:
        while not self._stop.wait(self.poll_s):
            late_ns = time.monotonic_ns() - self._last_ns
            if late_ns <= self.timeout_ns:
                continue
            if not self.stalled:
                self.stalled = True
                self.stalls += 1
                log.error("decision tick stalled for %.2f s: publishing the zero Twist until it runs again", late_ns * 1e-9)
            try:
                self.on_stall(late_ns * 1e-9)
            except Exception as exc:  # noqa: BLE001 -- the watchdog must outlive a failing publisher
                log.error("watchdog failed to publish the stop: %s: %s", type(exc).__name__, exc)


class TopicMonitor:
    """Checks every subscribed topic's publishers as discovery reports them, at each decision.

    Invariant: a publisher of another type than the node's on a subscribed topic (DDS never matches the two: the
    node would hear nothing), and a subscribed topic without a publisher of its type ``discovery_timeout`` after
    start-up, is a problem named in :attr:`problems` (topic -> sentence, for the status and /diagnostics) and logged
    once as an ERROR until it clears (logged once more, as INFO).
    """

    def __init__(self, transport: Transport, expected: dict[str, str], timeout_s: float) -> None:
        self.transport = transport
        self.expected = expected
        """Subscribed topic -> the ROS 2 type the node reads on it."""
        self.timeout_ns = int(timeout_s * 1e9)
        self.start_ns = time.monotonic_ns()
        self.problems: dict[str, str] = {}

    def check(self) -> dict[str, str]:
        """The problems now (see the invariant); logs the new and the cleared ones."""
        waited = time.monotonic_ns() - self.start_ns >= self.timeout_ns
        problems = {}
        for topic, expected in self.expected.items():
            seen = self.transport.publisher_types(topic)
            others = sorted(set(seen) - {expected})
            if others:
                problems[topic] = f"type mismatch on {topic}: expected {expected}, a publisher has {', '.join(others)}; DDS does not match them, the node hears nothing there"
            elif expected not in seen and waited:
                problems[topic] = f"no publisher on {topic} (expected type {expected}) {self.timeout_ns / 1e9:g} s after start-up"
        for topic, problem in problems.items():
            if self.problems.get(topic) != problem:
                log.error("%s", problem)
        for topic in set(self.problems) - set(problems):
            log.info("%s has a publisher of %s now", topic, self.expected[topic])
        self.problems = problems
        return problems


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
        inputs = {**self.core.inputs(), "cmd_vel": (Twist, self._forward)}
        for key, (message_type, handler) in inputs.items():
            self._subscribe(key, message_type, handler)
        self.topics = TopicMonitor(transport, {topics[key]: ros_type_name(kind) for key, (kind, _) in inputs.items()},
                                   self.config["discovery_timeout"])
        self.watchdog = TickWatchdog(self.config["watchdog_timeout"], self.config["update_period"], self._on_stall)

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

    def _forward(self, command: Twist, now_ns: int) -> None:
        modulated = self.core.on_cmd_vel(command, now_ns)
        if modulated is not None:  # the decision is stale while the tick stalls: a stop
            self._publish("cmd_vel_out", Twist() if self.watchdog.stalled else modulated, self.transport.now_ns())

    def _on_stall(self, stalled_s: float) -> None:
        """The watchdog's report of a stalled tick (its thread): the zero Twist, then an ERROR diagnostic."""
        now = self.transport.now_ns()
        self._publish("cmd_vel_out", Twist(), now)
        self._publish("diagnostics", stalled_tick(now, stalled_s, self.watchdog.stalls), now)

    def on_tick(self, now_ns: int) -> DecisionRecord:
        """Decide for the next period; publish a brake's or a stop's command, then GameInfo, the Marker,
        the status and the diagnostics (with the subscribed topics' problems, :class:`TopicMonitor`)."""
        self.watchdog.beat()
        record = self.core.decide(now_ns)
        problems: dict[str, str] = {}
        self._guarded("check the subscribed topics' publishers", lambda: problems.update(self.topics.check()))
        frame = self.config["map_frame"]
        lifetime = int(2 * self.config["update_period"] * 1e9)
        held = self.core.held
        outputs: dict[str, Callable[[], Any]] = {  # a brake's or stop's command first: it is the one that matters
            **({"cmd_vel_out": lambda: held} if held is not None else {}),
            "game_info": lambda: game_info(record, frame),
            "marker": lambda: conflict_marker(record, frame, lifetime),
            "status": lambda: status(record, problems),
            "diagnostics": lambda: diagnostics(record, self.watchdog.stalls, problems),
        }
        for key, build in outputs.items():  # each on its own: one failing output does not hide the others
            self._guarded(f"publish {key}", lambda: self._publish(key, build(), now_ns))
        return record

    def run(self, duration_s: float | None = None) -> None:
        """Spin until ``duration_s`` has passed (None: until :meth:`stop` or Ctrl-C), the watchdog watching."""
        self.watchdog.start()
        try:
            self.transport.spin(self.config["update_period"], self.on_tick, duration_s)
        finally:
            self.watchdog.stop()

    def stop(self) -> None:
        self.transport.stop()
