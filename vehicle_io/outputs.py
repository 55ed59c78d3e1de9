"""A decision as the node's output messages: the pod's GameInfo, a conflict-point Marker, a JSON status, diagnostics.

GameInfo carries exactly the pod's fields. Where a field has no value (no conflict, so no boxes;
no game, so no probabilities) it is ``-1`` for the box counts and NaN for the probabilities;
``yielding`` is True whenever the period is SLOW (a drawn yield, or an error): the game's, not the
envelope's. Why no game was played, the error and drop counts and the envelope's verdict, which
GameInfo has no field for, go on the status topic as ``std_msgs/String`` holding the
:class:`~vehicle_io.core.DecisionRecord` as JSON. The envelope's verdict also goes out as ROS's
standard ``diagnostic_msgs/DiagnosticArray``: the envelope's status first (level by state:
:data:`LEVELS`), then the inputs' (ERROR while a missing or stale input stops the pod), the
decision tick's (its stall count; the watchdog publishes it as ERROR while the tick stalls) and the
subscribed topics' (ERROR for a publisher of another type, or none after ``discovery_timeout``).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict

from chicken_traffic.controller import SLOW
from chicken_traffic.safety import BRAKE, COMMITTED, EMERGENCY, FREE, KEEP_OPTION
from vehicle_io.core import DecisionRecord
from vehicle_io.envelope import FAILED, INACTIVE, OFF
from vehicle_io.messages import (ColorRGBA, DiagnosticArray, DiagnosticStatus, Duration, GameInfo, Header, KeyValue, Marker, Point,
                                 Pose, Quaternion, String, Vector3, stamp)


def _planar_pose(xy: tuple[float, float] | None, yaw: float | None) -> Pose:
    """A pose on the ground plane; identity orientation when the heading is unknown."""
    if xy is None:
        return Pose()
    half = 0.5 * (yaw or 0.0)
    return Pose(position=Point(xy[0], xy[1], 0.0), orientation=Quaternion(0.0, 0.0, math.sin(half), math.cos(half)))


def game_info(record: DecisionRecord, frame_id: str) -> GameInfo:
    """The pod's ``pod2_msgs/GameInfo``: player 1 the vehicle, player 2 the pedestrian."""
    velocity = record.pedestrian_velocity
    heading = math.atan2(velocity[1], velocity[0]) if velocity else None
    return GameInfo(
        header=Header(stamp(record.stamp_ns), frame_id),
        game_played=record.game_played,
        yielding=record.action == SLOW,
        player1discrete=-1 if record.vehicle_boxes is None else record.vehicle_boxes,
        player2discrete=-1 if record.pedestrian_boxes is None else record.pedestrian_boxes,
        player1yieldprob=math.nan if record.vehicle_yield_prob is None else record.vehicle_yield_prob,
        player2yieldprob=math.nan if record.pedestrian_yield_prob is None else record.pedestrian_yield_prob,
        player1_pose=_planar_pose(record.vehicle_xy, record.vehicle_yaw),
        player2_pose=_planar_pose(record.pedestrian_xy, heading),
    )


MARKER_COLOURS = {
    "SLOW": ColorRGBA(0.9, 0.1, 0.1, 0.8),  # a game, the vehicle yields
    "FAST": ColorRGBA(1.0, 0.6, 0.0, 0.8),  # a game, the vehicle goes on
    "none": ColorRGBA(0.6, 0.6, 0.6, 0.5),  # a conflict point, no game
}


def conflict_marker(record: DecisionRecord, frame_id: str, lifetime_ns: int) -> Marker:
    """A sphere at the conflict point (coloured by the decision), or DELETE when there is none."""
    header = Header(stamp(record.stamp_ns), frame_id)
    if record.conflict_point is None:
        return Marker(header=header, ns="chicken", id=0, action=Marker.DELETE)
    x, y = record.conflict_point
    return Marker(
        header=header,
        ns="chicken",
        id=0,
        type=Marker.SPHERE,
        action=Marker.ADD,
        pose=Pose(position=Point(x, y, 0.0)),
        scale=Vector3(0.5, 0.5, 0.5),
        color=MARKER_COLOURS[record.action if record.game_played else "none"],
        lifetime=Duration(sec=lifetime_ns // 1_000_000_000, nanosec=lifetime_ns % 1_000_000_000),
        text=record.reason,
    )


def status(record: DecisionRecord, topics: dict[str, str] | None = None) -> String:
    """The whole decision, why-no-game and error counts included, and the subscribed ``topics``' problems (topic ->
    sentence, :class:`vehicle_io.node.TopicMonitor`; not the decision's: replay leaves them out) as JSON in a
    ``std_msgs/String``."""
    return String(json.dumps({**record.to_dict(), "topics": topics or {}}))


LEVELS = {
    FREE: DiagnosticStatus.OK, KEEP_OPTION: DiagnosticStatus.OK,
    BRAKE: DiagnosticStatus.WARN, COMMITTED: DiagnosticStatus.WARN, OFF: DiagnosticStatus.WARN,  # off: no safety net
    EMERGENCY: DiagnosticStatus.ERROR, FAILED: DiagnosticStatus.ERROR,
    INACTIVE: DiagnosticStatus.STALE,  # no pose or plan: the envelope cannot judge
}
"""Diagnostic level of each envelope state."""
DIAGNOSTIC_NAME = "chicken_speed_modulator: safety envelope"
INPUTS_NAME = "chicken_speed_modulator: inputs"
TICK_NAME = "chicken_speed_modulator: decision tick"
TOPICS_NAME = "chicken_speed_modulator: topics"
HARDWARE_ID = "chicken_speed_modulator"


def _text(value: object) -> str:
    """A key-value's text: numbers to the millimetre, booleans in lower case, "none" for no value."""
    if value is None:
        return "none"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return f"{value:.3f}"
    return str(value)


def diagnostics(record: DecisionRecord, stalls: int = 0, topics: dict[str, str] | None = None) -> DiagnosticArray:
    """The envelope's verdict of ``record`` (its message, every field as a key-value), the inputs' state, the
    tick's ``stalls`` so far, and the subscribed ``topics``' problems (ERROR with one key-value per topic, else OK)."""
    verdict = record.envelope
    values = [KeyValue(key, _text(value)) for key, value in asdict(verdict).items() if key != "message"]
    envelope = DiagnosticStatus(level=LEVELS[verdict.state], name=DIAGNOSTIC_NAME, message=verdict.message, hardware_id=HARDWARE_ID, values=values)
    inputs = DiagnosticStatus(
        level=DiagnosticStatus.OK if record.stopped is None else DiagnosticStatus.ERROR, name=INPUTS_NAME, hardware_id=HARDWARE_ID,
        message="inputs fresh" if record.stopped is None else f"stopped: {record.stopped}",
        values=[KeyValue(key, _text(getattr(record, key))) for key in ("stopped", "nav2_silent", "stamp_rejected", "dropped")])
    tick = DiagnosticStatus(level=DiagnosticStatus.OK, name=TICK_NAME, message="running", hardware_id=HARDWARE_ID, values=[KeyValue("stalls", str(stalls))])
    topics = topics or {}
    publishers = DiagnosticStatus(
        level=DiagnosticStatus.ERROR if topics else DiagnosticStatus.OK, name=TOPICS_NAME, hardware_id=HARDWARE_ID,
        message="; ".join(topics.values()) or "every subscribed topic has a publisher of its type",
        values=[KeyValue(topic, problem) for topic, problem in topics.items()])
    return DiagnosticArray(header=Header(stamp(record.stamp_ns), ""), status=[envelope, inputs, tick, publishers])


def stalled_tick(now_ns: int, stalled_s: float, stalls: int) -> DiagnosticArray:
    """The watchdog's report: the decision tick has not run for ``stalled_s``."""
    message = f"decision tick stalled for {stalled_s:.2f} s: publishing the zero Twist"
    status = DiagnosticStatus(level=DiagnosticStatus.ERROR, name=TICK_NAME, message=message, hardware_id=HARDWARE_ID,
                              values=[KeyValue("stalled_s", f"{stalled_s:.3f}"), KeyValue("stalls", str(stalls))])
    return DiagnosticArray(header=Header(stamp(now_ns), ""), status=[status])
