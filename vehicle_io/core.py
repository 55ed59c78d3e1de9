"""The ChickenSpeedModulator's state and decisions, free of any transport (the node, replay and tests share it).

Inputs arrive through ``on_pose``, ``on_plan``, the pedestrians' handler (``on_yolov8`` with
``on_yolov8_speed``, ``on_detections`` or ``on_people``, by ``pedestrian_source``), ``on_odom``
and ``on_cmd_vel`` with the node's clock in integer nanoseconds (:meth:`ModulatorCore.inputs` names
the subscribed ones); ``decide(now_ns)`` runs every update period and its result
holds until the next one. All game logic is :class:`chicken_traffic.ChickenController`'s.

Several pedestrians: every one's game is played (``decide_batch``) and the pod takes the slowest
of their multipliers (:func:`chicken_traffic.safety.slowest_per_agent`, the rule of every adapter);
the record describes the binding game (the slowest, the most urgent of equals).

Under ``safety: envelope`` (the default) every decision also runs the safety envelope
(:mod:`vehicle_io.envelope`), which caps the pod's speed until the next decision.

Safety invariants:

- ``on_cmd_vel`` returns nav2's command through :func:`vehicle_io.modulation.modulate`, scaled by
  the held decision's multiplier (1.0 or the controller's ``slow_multiplier``; 1.0 while the
  envelope's pod ``clears``, committed to a crossing: it does not slow onto it) and held to the
  envelope's cap: never faster than nav2's command, a stop is the zero Twist, else angular
  unchanged, reversing unchanged;
- the cap holds from one decision to the next, so a command arriving between decisions is capped
  by the latest; in ``brake``, ``emergency`` or an envelope error, every decision also publishes
  the capped command itself (``held``: nav2's latest capped if one arrived since the previous
  decision, else the zero Twist: a silent nav2 is never replayed), so the stop holds while it is
  needed even when nav2 falls silent;
- stale perception fails safe: a track not seen for ``pedestrian_timeout`` is FAST for the game
  (``pedestrian-timeout``) but never gone for the envelope, which counts it as possibly anywhere
  its FAST speed could have taken it; tracks are forgotten only while perception reports without
  them (after ``10 * pedestrian_timeout``), never because it fell silent; no pedestrian ever seen
  (or all forgotten): no cap;
- no pose, a pose older than ``pose_timeout``, no plan, no pedestrian, or pedestrian tracks
  older than ``pedestrian_timeout``: FAST for the game, and ``reason`` says why; without a pose
  or a plan the envelope is ``inactive`` (it cannot place the pod);
- the envelope's pod speed is, under ``speed_source: odometry`` (the default), the planar norm
  |(vx, vy)| of the latest odometry's twist: never below its |vx|, the forward speed, whatever the
  child frame's heading; under ``speed_source: commanded`` the node's last published speed;
- missing inputs fail safe: until the first decision, and from any decision at which the pose is
  missing or older than ``pose_timeout``, the plan missing or older than ``plan_timeout``, no
  pedestrian message (an empty one, or one with no pedestrian, counts) arrived for
  ``perception_timeout``, or (``speed_source: odometry``) the odometry is missing, older than
  ``odom_timeout`` or rtabmap's lost-odometry message (variance 9999), the node publishes
  the zero Twist for every nav2 command, reversing included, and at every decision while nav2
  speaks (``stopped`` names the input); an input's age is counted from its stamp (or its arrival,
  if later or unstamped), and an age below zero (the clock stepped back past it) counts as stale;
- nav2 silent for ``cmd_vel_timeout``: the first decision after publishes the zero Twist once,
  then nothing until nav2 speaks again (``nav2_silent``), as nav2's velocity smoother does at its
  ``velocity_timeout`` and twist_mux at an input's ``timeout``; a brake or a stop of the envelope
  keeps publishing its zero at every decision as before;
- a header stamp more than ``stamp_tolerance.future`` ahead of the node's clock or more than
  ``stamp_tolerance.past`` behind it drops the message (one detection at a time), counted in
  ``dropped`` and ``stamp_rejected``; a zero stamp means unstamped: its arrival counts;
- a malformed message (NaN or infinite values, a path of fewer than two distinct points, a frame
  other than ``map_frame``) is dropped with one log line and counted; it never raises; a yolov8
  detection's frame is its ``bbox3d.frame_id``, else the array's header's;
- a yolov8 pedestrian's velocity is the one ``/yolo/detections_speed`` reported for its tracking id
  when stamped within ``speed_slop`` of the detection, else estimated from its positions as for
  vision_msgs: a silent speed topic costs the reported velocities after ``speed_slop``, never the
  pedestrian;
- an exception inside the decision code never escapes ``decide``: it is logged, counted in
  ``errors``, and that period is SLOW; one inside the envelope's code makes that period a stop.
"""

from __future__ import annotations

import logging
import math
import secrets
from collections import Counter
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from chicken_traffic.controller import FAST, SLOW, BatchDecision, ChickenController
from chicken_traffic.safety import FREE, slowest_per_agent
from vehicle_io.envelope import FAILED, INACTIVE, OFF, STOPPING, EnvelopeStatus, PodEnvelope
from vehicle_io.messages import Detection3DArray, DetectionArray, Odometry, Path, People, Point, PoseWithCovarianceStamped, Twist, stamp_ns
from vehicle_io.modulation import forward_speed, is_finite_twist, modulate
from vehicle_io.tracking import PedestrianTracker, Track

log = logging.getLogger("vehicle_io")

# Why no game was played, besides the controller's own reasons (Decision.reason)
STARTING = "starting"
NO_POSE = "no-pose"
POSE_TIMEOUT = "pose-timeout"
NO_PLAN = "no-plan"
PLAN_TIMEOUT = "plan-timeout"
NO_PEDESTRIAN = "no-pedestrian"
PEDESTRIAN_TIMEOUT = "pedestrian-timeout"
NO_PERCEPTION = "no-perception"
PERCEPTION_TIMEOUT = "perception-timeout"
NO_ODOMETRY = "no-odometry"
ODOMETRY_TIMEOUT = "odometry-timeout"
ERROR = "error"

SECOND = 1_000_000_000
LOST_VARIANCE = 9999.0
"""rtabmap's odometry publishes this variance (its BAD_COVARIANCE), zeros elsewhere, when it has lost track."""


@dataclass(frozen=True)
class DecisionRecord:
    """One decision of the node, as published on the status topic (None where it does not apply)."""

    stamp_ns: int
    action: str
    speed_multiplier: float
    reason: str
    game_played: bool
    vehicle_boxes: int | None = None
    pedestrian_boxes: int | None = None
    game_boxes: int | None = None
    vehicle_yield_prob: float | None = None
    pedestrian_yield_prob: float | None = None
    conflict_point: tuple[float, float] | None = None
    vehicle_xy: tuple[float, float] | None = None
    vehicle_yaw: float | None = None
    pedestrian_track: str | None = None
    pedestrian_xy: tuple[float, float] | None = None
    pedestrian_velocity: tuple[float, float] | None = None
    errors: int = 0
    dropped: int = 0
    stamp_rejected: int = 0
    """Messages (or detections) dropped for a stamp out of ``stamp_tolerance``, counted in ``dropped`` too."""
    stopped: str | None = None
    """The input whose absence stops the pod until the next decision (a reason such as ``pose-timeout``), else None."""
    nav2_silent: bool = False
    """No cmd_vel from nav2 for ``cmd_vel_timeout``."""
    envelope: EnvelopeStatus | None = None
    """The safety envelope's verdict (None only before it ran)."""

    def to_dict(self) -> dict[str, Any]:
        record = asdict(self)
        for key in ("conflict_point", "vehicle_xy", "pedestrian_xy", "pedestrian_velocity"):
            record[key] = None if record[key] is None else list(record[key])
        return record


@dataclass(frozen=True)
class _Stamped:
    value: Any
    seen_ns: int


class ModulatorCore:
    """Holds the latest inputs and the current decision; see the module docstring for the invariants."""

    def __init__(self, config: dict[str, Any]) -> None:
        self.config = config
        controller_settings = dict(config["controller"])
        if controller_settings.get("seed") is None:  # record the seed actually used: replay is identical
            controller_settings["seed"] = secrets.randbits(31)
            config["controller"] = controller_settings
        self.controller = ChickenController(**controller_settings)
        self.tracker = PedestrianTracker(config["velocity_smoothing"], config["track_gate"], int(10 * config["pedestrian_timeout"] * SECOND))
        self.pose: _Stamped | None = None
        self.plan: _Stamped | None = None
        self.envelope = PodEnvelope.from_config(config, self.controller.config) if config["safety"] == "envelope" else None
        self.errors = 0
        self.dropped: Counter[str] = Counter()
        self.stamp_rejected = 0
        self.current = DecisionRecord(0, FAST, 1.0, STARTING, False, stopped=STARTING)
        self.nav2: Twist | None = None
        """nav2's latest finite command."""
        self.nav2_seen_ns: int | None = None
        self.perception_seen_ns: int | None = None
        """When the latest pedestrian message (detections or people, an empty one included) was taken."""
        self._nav2_since_decision = False
        self._silence_stopped = False
        """The zero Twist of nav2's silence went out already: the next comes after nav2 speaks again."""
        self.commanded_speed = 0.0
        """The pod's speed as far as the node knows (m/s): its last published forward speed; the
        driver moves only on this node's output, so 0 before the first."""
        self.held: Twist | None = None
        """The command the latest decision publishes itself (a brake or a stop), else None."""
        self.odometry: _Stamped | None = None
        """The pod's latest measured planar speed (m/s) and when it was measured."""
        self.reported_velocities: dict[str, _Stamped] = {}
        """/yolo/detections_speed's latest velocity per tracking id, with when it was measured."""

    def inputs(self) -> dict[str, tuple[type, Callable[[Any, int], bool]]]:
        """The subscribed inputs but nav2's cmd_vel: topic key of the configuration -> (message type, handler)."""
        source = self.config["pedestrian_source"]
        pedestrians: dict[str, tuple[type, Callable[[Any, int], bool]]] = {
            "yolov8": {"detections": (DetectionArray, self.on_yolov8), "detections_speed": (DetectionArray, self.on_yolov8_speed)},
            "detections": {"detections": (Detection3DArray, self.on_detections)},
            "people": {"people": (People, self.on_people)},
        }[source]
        odometry = {"odom": (Odometry, self.on_odom)} if self.config["speed_source"] == "odometry" else {}
        return {"pose": (PoseWithCovarianceStamped, self.on_pose), "plan": (Path, self.on_plan), **pedestrians, **odometry}

    @property
    def seed(self) -> int:
        return self.config["controller"]["seed"]

    def _drop(self, topic: str, why: str) -> None:
        self.dropped[topic] += 1
        log.warning("dropped a %s message: %s", topic, why)

    def _frame_ok(self, topic: str, frame_id: str) -> bool:
        if frame_id != self.config["map_frame"]:
            self._drop(topic, f"frame {frame_id!r}, expected {self.config['map_frame']!r}")
            return False
        return True

    def _stamp_ok(self, topic: str, stamp: int, now_ns: int) -> bool:
        """False (dropped and counted) for a stamp outside ``stamp_tolerance`` of the node's clock; 0 is unstamped."""
        tolerance = self.config["stamp_tolerance"]
        ahead = stamp - now_ns
        if stamp == 0 or -tolerance["past"] * SECOND <= ahead <= tolerance["future"] * SECOND:
            return True
        self.stamp_rejected += 1
        self._drop(topic, f"stamp {ahead / SECOND:+.3f} s from the node's clock, allowed -{tolerance['past']} to +{tolerance['future']} s (stamp_tolerance)")
        return False

    @staticmethod
    def _measured(stamp: int, now_ns: int) -> int:
        """When an accepted message's content was measured: its stamp, or its arrival when unstamped or later."""
        return min(stamp, now_ns) if stamp else now_ns

    @staticmethod
    def _fresh(seen_ns: int | None, timeout_s: float, now_ns: int) -> bool:
        """Seen at most ``timeout_s`` before ``now_ns``; never when seen after it (the clock stepped back)."""
        return seen_ns is not None and 0 <= now_ns - seen_ns <= timeout_s * SECOND

    def on_pose(self, message: PoseWithCovarianceStamped, now_ns: int) -> bool:
        """Keep the vehicle's pose; False (and one log line) when the message is dropped."""
        pose = message.pose.pose
        values = (pose.position.x, pose.position.y, pose.position.z, pose.orientation.x, pose.orientation.y, pose.orientation.z, pose.orientation.w)
        if not all(math.isfinite(v) for v in values):
            self._drop("pose", "NaN or infinite values")
            return False
        stamp = stamp_ns(message.header.stamp)
        if not (self._frame_ok("pose", message.header.frame_id) and self._stamp_ok("pose", stamp, now_ns)):
            return False
        q = pose.orientation
        yaw = math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))
        self.pose = _Stamped(((pose.position.x, pose.position.y), yaw), self._measured(stamp, now_ns))
        return True

    def on_plan(self, message: Path, now_ns: int) -> bool:
        """Keep nav2's planned path as an (M, 2) array; False when dropped."""
        stamp = stamp_ns(message.header.stamp)
        if not (self._frame_ok("plan", message.header.frame_id) and self._stamp_ok("plan", stamp, now_ns)):
            return False
        points = np.array([(p.pose.position.x, p.pose.position.y) for p in message.poses], dtype=float).reshape(-1, 2)
        if not np.all(np.isfinite(points)):
            self._drop("plan", "NaN or infinite values")
            return False
        if len(points) < 2 or not np.any(np.diff(points, axis=0)):
            self._drop("plan", f"a path needs two distinct points, got {len(points)} point(s)")
            return False
        self.plan = _Stamped(points, self._measured(stamp, now_ns))
        return True

    def on_detections(self, message: Detection3DArray, now_ns: int) -> bool:
        """Update the pedestrian tracks from vision_msgs; malformed detections are dropped one by one.

        False when the message, or every pedestrian detection in it, was dropped.
        """
        array_stamp = stamp_ns(message.header.stamp)
        if not (self._frame_ok("detections", message.header.frame_id) and self._stamp_ok("detections", array_stamp, now_ns)):
            return False
        classes = self.config["pedestrian_classes"]
        candidates = [
            (stamp_ns(d.header.stamp) or array_stamp, self._position("detections", d.id, d.header.frame_id or self.config["map_frame"], d.bbox.center.position), None)
            for d in message.detections if not classes or any(result.hypothesis.class_id in classes for result in d.results)
        ]
        return self._track("detections", candidates, array_stamp, now_ns)

    def on_yolov8(self, message: DetectionArray, now_ns: int) -> bool:
        """Update the tracks from the pod's yolov8_msgs on /yolo/detections_3d: ``bbox3d.center.position`` of each
        detection whose ``class_name`` is a pedestrian's, its velocity paired from /yolo/detections_speed by tracking
        ``id`` (see the invariants); False when the message, or every pedestrian detection in it, was dropped."""
        array_stamp = stamp_ns(message.header.stamp)
        if not self._stamp_ok("detections", array_stamp, now_ns):
            return False
        measured = self._measured(array_stamp, now_ns)
        names = self.config["pedestrian_class_names"]
        candidates = [
            (array_stamp, self._position("detections", d.id, d.bbox3d.frame_id or message.header.frame_id, d.bbox3d.center.position),
             self._reported_velocity(d.id, measured))
            for d in message.detections if not names or d.class_name in names
        ]
        return self._track("detections", candidates, array_stamp, now_ns)

    def on_yolov8_speed(self, message: DetectionArray, now_ns: int) -> bool:
        """Keep the velocity /yolo/detections_speed reports per tracking id (``velocity.linear``, in the detection's frame,
        which must be the map frame); False when nothing in the message was taken."""
        stamp = stamp_ns(message.header.stamp)
        if not self._stamp_ok("detections_speed", stamp, now_ns):
            return False
        measured = self._measured(stamp, now_ns)
        taken = 0
        for detection in message.detections:
            velocity = detection.velocity.linear
            if not detection.id or not self._frame_ok("detections_speed", detection.bbox3d.frame_id or message.header.frame_id):
                continue
            if not (math.isfinite(velocity.x) and math.isfinite(velocity.y)):
                self._drop("detections_speed", f"detection {detection.id!r} has a NaN or infinite velocity")
                continue
            self.reported_velocities[detection.id] = _Stamped((velocity.x, velocity.y), measured)
            taken += 1
        horizon = now_ns - int(10 * self.config["pedestrian_timeout"] * SECOND)  # the table stays small, as the tracker's
        self.reported_velocities = {key: v for key, v in self.reported_velocities.items() if v.seen_ns >= horizon}
        return taken > 0

    def _reported_velocity(self, track_id: str, measured_ns: int) -> tuple[float, float] | None:
        """The velocity /yolo/detections_speed reported for ``track_id`` within ``speed_slop`` of ``measured_ns``, else None."""
        reported = self.reported_velocities.get(track_id) if track_id else None
        if reported is None or abs(reported.seen_ns - measured_ns) > self.config["speed_slop"] * SECOND:
            return None
        return reported.value

    def on_people(self, message: People, now_ns: int) -> bool:
        """Update the tracks from people_msgs/People, whose velocities are used as they are; False when all are dropped."""
        stamp = stamp_ns(message.header.stamp)
        if not (self._frame_ok("people", message.header.frame_id) and self._stamp_ok("people", stamp, now_ns)):
            return False
        candidates = []
        for person in message.people:
            observation, velocity = (person.name, person.position.x, person.position.y), (person.velocity.x, person.velocity.y)
            if not all(math.isfinite(v) for v in (*observation[1:], *velocity)):
                self._drop("people", f"person {person.name!r} has NaN or infinite values")
                observation = None
            candidates.append((stamp, observation, velocity))
        return self._track("people", candidates, stamp, now_ns)

    def _position(self, topic: str, track_id: str, frame_id: str, position: Point) -> tuple[str, float, float] | None:
        """``(id, x, y)`` of a pedestrian in ``frame_id``, or None (dropped and counted) for another frame or a non-finite position."""
        if not self._frame_ok(topic, frame_id):
            return None
        if not (math.isfinite(position.x) and math.isfinite(position.y)):
            self._drop(topic, f"detection {track_id!r} has NaN or infinite coordinates")
            return None
        return track_id, position.x, position.y

    def _track(self, topic: str, candidates: list[tuple[int, tuple[str, float, float] | None, tuple[float, float] | None]],
               array_stamp: int, now_ns: int) -> bool:
        """Update the tracks with one message's pedestrians: ``(stamp, (id, x, y) or None if dropped, velocity or None)``
        each, a stamp outside ``stamp_tolerance`` dropping that one; True when perception reported (see the invariants)."""
        dropped = self.dropped[topic]
        by_stamp: dict[int, tuple[list[tuple[str, float, float]], list[tuple[float, float] | None]]] = {}
        for own_stamp, observation, velocity in candidates:
            if observation is not None and self._stamp_ok(topic, own_stamp, now_ns):
                observations, velocities = by_stamp.setdefault(self._measured(own_stamp, now_ns), ([], []))
                observations.append(observation)
                velocities.append(velocity)
        for measured_ns, (observations, velocities) in by_stamp.items():
            self.tracker.update(observations, measured_ns, measured_ns, velocities)
        if self.dropped[topic] == dropped:  # a clean report: who is missing from it may be gone
            self.tracker.forget(now_ns)
        reported = bool(by_stamp) or not candidates
        if reported:
            self.perception_seen_ns = self._measured(array_stamp, now_ns)
        return reported

    def on_odom(self, message: Odometry, now_ns: int) -> bool:
        """Keep the pod's measured planar speed from nav_msgs/Odometry; False (dropped, counted) when not finite,
        rtabmap's lost-odometry message, or stamped outside ``stamp_tolerance``."""
        linear = message.twist.twist.linear
        if not (math.isfinite(linear.x) and math.isfinite(linear.y)):
            self._drop("odom", "NaN or infinite values")
            return False
        if message.pose.covariance[0] >= LOST_VARIANCE or message.twist.covariance[0] >= LOST_VARIANCE:
            self._drop("odom", f"odometry lost (variance {LOST_VARIANCE:g}, rtabmap's null odometry)")
            return False
        stamp = stamp_ns(message.header.stamp)
        if not self._stamp_ok("odom", stamp, now_ns):
            return False
        self.odometry = _Stamped(math.hypot(linear.x, linear.y), self._measured(stamp, now_ns))
        return True

    def on_cmd_vel(self, command: Twist, now_ns: int) -> Twist | None:
        """nav2's command (taken at ``now_ns``) modulated by the current decision and capped by the envelope; the zero
        Twist while an input is missing (``stopped``); None (dropped) when it is not finite."""
        if not is_finite_twist(command):
            self._drop("cmd_vel", "NaN or infinite values")
            return None
        self.nav2, self._nav2_since_decision = command, True
        self.nav2_seen_ns, self._silence_stopped = now_ns, False
        return self._command(command)

    def _command(self, command: Twist) -> Twist:
        """``command`` under the held decision, remembered as the pod's commanded speed."""
        if self.current.stopped is not None:  # blind: no motion at all, reversing included
            self.commanded_speed = 0.0
            return Twist()
        envelope = self.current.envelope
        multiplier = 1.0 if envelope is not None and envelope.clears else self.current.speed_multiplier
        cap = math.inf if envelope is None or envelope.cap_mps is None else envelope.cap_mps
        output = modulate(command, multiplier, cap)
        self.commanded_speed = forward_speed(output)
        return output

    def decide(self, now_ns: int) -> DecisionRecord:
        """The decision for the next period and, on a brake or a stop, the command it publishes
        (``held``); never raises (see the invariants)."""
        try:
            record = self._decide(now_ns)
        except Exception as exc:  # noqa: BLE001 -- the node must outlive any bug in the decision code
            self.errors += 1
            log.error("decision failed, SLOW for this period: %s: %s", type(exc).__name__, exc)
            slow = self.controller.config.slow_multiplier
            record = DecisionRecord(now_ns, SLOW, slow, ERROR, False)
        envelope = self._guarded_envelope(now_ns, record.speed_multiplier)
        nav2_silent = not self._fresh(self.nav2_seen_ns, self.config["cmd_vel_timeout"], now_ns)
        self.current = replace(record, envelope=envelope, errors=self.errors, dropped=self.dropped.total(), stamp_rejected=self.stamp_rejected,
                               stopped=self._missing_input(now_ns), nav2_silent=nav2_silent)
        self.held = self._held()
        self._nav2_since_decision = False
        return self.current

    def _missing_input(self, now_ns: int) -> str | None:
        """The input whose absence stops the pod (see the invariants), else None."""
        reason, _ = self._scene(now_ns)
        if reason is not None:
            return reason
        if not self._fresh(self.perception_seen_ns, self.config["perception_timeout"], now_ns):
            return NO_PERCEPTION if self.perception_seen_ns is None else PERCEPTION_TIMEOUT
        if self.config["speed_source"] == "odometry" and not self._fresh(self.odometry and self.odometry.seen_ns, self.config["odom_timeout"], now_ns):
            return NO_ODOMETRY if self.odometry is None else ODOMETRY_TIMEOUT
        return None

    def _held(self) -> Twist | None:
        """What a decision publishes itself. A brake or a stop of the envelope, and a missing input while nav2 speaks:
        nav2's latest command under the decision, if it came since the previous decision, else the zero Twist; None
        while nav2 reverses (that passes unchanged, as nav2 sends it). nav2 silent: the zero Twist once."""
        braking = self.current.envelope.state in STOPPING
        if self.current.nav2_silent and not braking:
            if self._silence_stopped:
                return None
            self._silence_stopped = True
            return self._command(Twist())
        if not (braking or self.current.stopped):
            return None
        if not self._nav2_since_decision:
            return self._command(Twist())
        return None if self.nav2.linear.x < 0 and not self.current.stopped else self._command(self.nav2)

    def _no_game(self, now_ns: int, reason: str, **known: Any) -> DecisionRecord:
        return DecisionRecord(now_ns, FAST, 1.0, reason, False, **known)

    def _scene(self, now_ns: int) -> tuple[str | None, dict[str, Any]]:
        """Why the pod cannot be placed on its plan now (None: it can), and what is known of it."""
        cfg = self.config
        if self.pose is None:
            return NO_POSE, {}
        if not self._fresh(self.pose.seen_ns, cfg["pose_timeout"], now_ns):
            return POSE_TIMEOUT, {}
        vehicle_xy, vehicle_yaw = self.pose.value
        known = {"vehicle_xy": vehicle_xy, "vehicle_yaw": vehicle_yaw}
        if self.plan is None:
            return NO_PLAN, known
        if not self._fresh(self.plan.seen_ns, cfg["plan_timeout"], now_ns):
            return PLAN_TIMEOUT, known
        return None, known

    def _decide(self, now_ns: int) -> DecisionRecord:
        reason, known = self._scene(now_ns)
        if reason is not None:
            return self._no_game(now_ns, reason, **known)
        tracks = self.tracker.fresh(now_ns, int(self.config["pedestrian_timeout"] * SECOND))
        if not tracks:
            return self._no_game(now_ns, PEDESTRIAN_TIMEOUT if self.tracker.tracks else NO_PEDESTRIAN, **known)
        return self._play(now_ns, known, tracks)

    def _play(self, now_ns: int, known: dict[str, Any], tracks: dict[str, Track]) -> DecisionRecord:
        """Every pedestrian's game; the pod takes the slowest multiplier, the record the binding game."""
        keys = list(tracks)
        pedestrians = [(tracks[k].position, tracks[k].velocity or (0.0, 0.0)) for k in keys]
        positions, velocities = zip(*pedestrians)
        batch = self.controller.decide_batch(known["vehicle_xy"], self.plan.value, positions, velocities)
        multiplier = slowest_per_agent(np.zeros(len(keys), dtype=int), np.where(batch.interesting, batch.speed_multiplier, np.nan)).get(0, 1.0)
        chosen = _binding_game(batch, multiplier)
        decision = batch[chosen]
        track = {"pedestrian_track": keys[chosen], "pedestrian_xy": pedestrians[chosen][0], "pedestrian_velocity": pedestrians[chosen][1]}
        return DecisionRecord(
            stamp_ns=now_ns,
            action=decision.action,
            speed_multiplier=decision.speed_multiplier,
            reason=decision.reason,
            game_played=decision.interesting,
            vehicle_boxes=decision.vehicle_boxes,
            pedestrian_boxes=decision.pedestrian_boxes,
            game_boxes=decision.game_boxes,
            vehicle_yield_prob=decision.vehicle_yield_prob,
            pedestrian_yield_prob=decision.pedestrian_yield_prob,
            conflict_point=decision.conflict_point,
            **known,
            **track,
        )

    def _guarded_envelope(self, now_ns: int, multiplier: float) -> EnvelopeStatus:
        """The envelope's verdict; an exception in its code is a stop for this period, logged and counted."""
        if self.envelope is None:
            return EnvelopeStatus(OFF, message="off (safety: none): the game's command alone")
        try:
            return self._envelope(now_ns, multiplier)
        except Exception as exc:  # noqa: BLE001 -- a bug in the envelope must stop the pod, not the node
            self.errors += 1
            log.error("safety envelope failed, stopping for this period: %s: %s", type(exc).__name__, exc)
            return EnvelopeStatus(FAILED, cap_mps=0.0, message=f"error: {type(exc).__name__}: {exc}")

    def _envelope(self, now_ns: int, multiplier: float) -> EnvelopeStatus:
        """The envelope over every track, stale ones included, at the game's command."""
        reason, known = self._scene(now_ns)
        if reason is not None:
            return EnvelopeStatus(INACTIVE, message=f"inactive: {reason}")
        if not self.tracker.tracks:
            return EnvelopeStatus(FREE, message="no pedestrian tracked")
        pairs = self.envelope.pairs(known["vehicle_xy"], self.plan.value, self.tracker.tracks, now_ns)
        if not len(pairs):
            return EnvelopeStatus(FREE, message="no pedestrian's path meets the plan")
        # the fastest the pod may be asked for before the next decision: its FAST speed, or nav2's if faster
        desired = max(self.controller.config.vehicle_fast_speed, 0.0 if self.nav2 is None else forward_speed(self.nav2))
        if self.config["speed_source"] == "odometry":  # a missing one stops the pod at this decision (_missing_input)
            return self.envelope.decide(pairs, desired * multiplier, desired, self.odometry.value if self.odometry else 0.0, "odometry")
        return self.envelope.decide(pairs, desired * multiplier, desired, self.commanded_speed, "commanded")


def _binding_game(batch: BatchDecision, multiplier: float) -> int:
    """The pair a decision reports: the most urgent (earliest vehicle arrival) of the games drawn at the
    pod's ``multiplier``; with no game the most urgent conflict; else the first pedestrian."""
    candidates = batch.interesting & (batch.speed_multiplier == multiplier)
    if not candidates.any():
        candidates = np.isfinite(batch.vehicle_time)
    if not candidates.any():
        return 0
    urgency = np.where(candidates, batch.vehicle_time, np.inf)
    return int(np.argmin(urgency))
