"""Issue 14, in process: the pod's yolov8_msgs detections (positions, velocities paired by tracking id, class and frame
rules) and its odometry (the envelope's measured speed; missing, stale or lost odometry stops the pod).

The process-level runs (a peer with the pod's types, a peer with the wrong type) are in ``test_ros_pod_process.py``.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

pytest.importorskip("cyclonedds")

from test_ros_safety import SECOND, T0, header, plan, pose  # noqa: E402

from vehicle_io import messages as m  # noqa: E402
from vehicle_io.config import default_config  # noqa: E402
from vehicle_io.core import ModulatorCore  # noqa: E402

FORWARD = m.Twist(m.Vector3(0.2, 0.0, 0.0), m.Vector3(0.0, 0.0, 0.3))
LONG_PLAN = ((0.0, 0.0), (20.0, 0.0))


def pod_core(**settings) -> ModulatorCore:
    """The pod's defaults (pedestrian_source yolov8, speed_source odometry), seed 0."""
    config = default_config()
    config["controller"]["seed"] = 0
    config.update(settings)
    return ModulatorCore(config)


def yolo(t_ns: int, *detections: m.Detection, frame: str = "camera_color_optical_frame") -> m.DetectionArray:
    """A yolov8 DetectionArray as the pod's detector stamps it: the camera's header, positions in bbox3d's frame."""
    return m.DetectionArray(header(t_ns, frame), list(detections))


def person(x: float, y: float, track: str = "7", frame: str = "map", class_name: str = "person",
           velocity: tuple[float, float] = (0.0, 0.0)) -> m.Detection:
    return m.Detection(class_id=0, class_name=class_name, score=0.9, id=track,
                       bbox3d=m.YoloBoundingBox3D(m.Pose(m.Point(x, y, 0.9)), m.Vector3(0.5, 0.5, 1.8), frame),
                       velocity=m.Twist(m.Vector3(velocity[0], velocity[1], 0.0)))


def odometry(t_ns: int, vx: float, vy: float = 0.0, variance: float = 0.01) -> m.Odometry:
    covariance = [0.0] * 36
    covariance[0] = covariance[7] = variance
    return m.Odometry(header(t_ns, "odom"), "base_link", m.PoseWithCovariance(m.Pose(), list(covariance)),
                      m.TwistWithCovariance(m.Twist(m.Vector3(vx, vy, 0.0)), list(covariance)))


def placed(core: ModulatorCore, t_ns: int = T0) -> ModulatorCore:
    core.on_pose(pose(t_ns), t_ns)
    core.on_plan(plan(t_ns, LONG_PLAN), t_ns)
    return core


# -- yolov8 detections ------------------------------------------------------------------------------------------

def test_positions_come_from_bbox3d_in_its_frame_and_only_people_count():
    core = pod_core()
    taken = core.on_yolov8(yolo(T0, person(3.0, -2.0, "7"), person(5.0, 1.0, "9", class_name="car"), person(4.0, 0.0, "8", frame="")), T0)
    assert taken and set(core.tracker.tracks) == {"7"}, "the car is no pedestrian; '8' has no frame of its own and the header's is the camera's"
    assert core.tracker.tracks["7"].position == (3.0, -2.0)
    assert core.dropped["detections"] == 1, "'8' in the camera's frame: dropped and counted, as the vision_msgs rule"
    core.on_yolov8(yolo(T0 + 1, person(4.0, 0.0, "8", frame=""), frame="map"), T0 + 1)
    assert core.tracker.tracks["8"].position == (4.0, 0.0), "without bbox3d.frame_id the header's frame (map) holds"
    core.on_yolov8(yolo(T0 + 2, person(1.0, 1.0, "6", frame="odom")), T0 + 2)
    assert "6" not in core.tracker.tracks and core.dropped["detections"] == 2


def test_class_names_are_a_setting_and_empty_takes_every_detection():
    core = pod_core(pedestrian_class_names=[])
    core.on_yolov8(yolo(T0, person(5.0, 1.0, "9", class_name="car")), T0)
    assert set(core.tracker.tracks) == {"9"}


def test_a_report_of_only_other_classes_is_perception_reporting():
    """perception_timeout is about perception speaking: a frame with only a car is a report of nobody."""
    core = pod_core()
    assert core.on_yolov8(yolo(T0, person(5.0, 1.0, "9", class_name="car")), T0)
    assert core.perception_seen_ns == T0 and not core.tracker.tracks


def test_the_reported_velocity_pairs_by_tracking_id():
    """The speed topic says 7 walks at (0, 0.4) though its positions stand still: that velocity is 7's; 8's positions
    move and the speed topic says nothing of 8: its velocity is estimated from them."""
    core = pod_core()
    core.on_yolov8(yolo(T0, person(3.0, -2.0, "7"), person(6.0, -1.0, "8")), T0)
    core.on_yolov8_speed(yolo(T0, person(3.0, -2.0, "7", velocity=(0.0, 0.4))), T0)
    later = T0 + SECOND // 10
    core.on_yolov8(yolo(later, person(3.0, -2.0, "7"), person(6.0, -0.95, "8")), later)
    assert core.tracker.tracks["7"].velocity == (0.0, 0.4)
    assert core.tracker.tracks["8"].velocity == pytest.approx((0.0, 0.5)), "0.05 m in 0.1 s, first estimate unsmoothed"


@pytest.mark.parametrize(("gap_ns", "paired"), [(SECOND // 2, True), (SECOND // 2 + 1, False)])
def test_a_silent_speed_topic_falls_back_to_estimates_after_speed_slop(gap_ns, paired):
    """speed_slop (0.5 s, the pod's synchroniser's): a velocity stamped 0.5 s before the detection still pairs, one
    a nanosecond older does not, and the position-based estimate takes over: 0.1 m in 0.5 s along y, smoothed
    (velocity_smoothing 0.5) with the velocity the first detection was paired with, (0.3, 0)."""
    core = pod_core()
    core.on_yolov8_speed(yolo(T0, person(3.0, -2.0, "7", velocity=(0.3, 0.0))), T0)
    core.on_yolov8(yolo(T0, person(3.0, -2.0, "7")), T0)
    later = T0 + gap_ns
    core.on_yolov8(yolo(later, person(3.0, -1.9, "7")), later)
    expected = (0.3, 0.0) if paired else (0.5 * 0.0 + 0.5 * 0.3, 0.5 * 0.1 / (gap_ns / SECOND) + 0.5 * 0.0)
    assert core.tracker.tracks["7"].velocity == pytest.approx(expected)


def test_speed_messages_are_checked_like_the_others():
    core = pod_core()
    assert not core.on_yolov8_speed(yolo(T0 - 2 * SECOND, person(3.0, -2.0, "7", velocity=(0.0, 0.4))), T0), "stamped 2 s ago"
    assert core.stamp_rejected == 1
    assert not core.on_yolov8_speed(yolo(T0, person(3.0, -2.0, "7", velocity=(math.nan, 0.4))), T0)
    assert not core.on_yolov8_speed(yolo(T0, person(3.0, -2.0, "7", frame="odom", velocity=(0.0, 0.4))), T0)
    assert core.reported_velocities == {} and core.dropped["detections_speed"] == 3


# -- odometry -------------------------------------------------------------------------------------------------

def test_the_envelope_takes_the_measured_speed():
    """Odometry's |(0.3, 0.4)| = 0.5 m/s is the pod's speed for the envelope, not the 0 it has commanded so far."""
    core = placed(pod_core())
    core.on_yolov8_speed(yolo(T0, person(3.0, -2.0, "7", velocity=(0.0, 0.4))), T0)
    core.on_yolov8(yolo(T0, person(3.0, -2.0, "7")), T0)
    core.on_odom(odometry(T0, 0.3, 0.4), T0)
    record = core.decide(T0)
    assert record.stopped is None and core.commanded_speed == 0.0
    assert (record.envelope.vehicle_speed_mps, record.envelope.speed_source) == (0.5, "odometry")
    commanded = placed(pod_core(speed_source="commanded"))
    commanded.on_yolov8_speed(yolo(T0, person(3.0, -2.0, "7", velocity=(0.0, 0.4))), T0)
    commanded.on_yolov8(yolo(T0, person(3.0, -2.0, "7")), T0)
    verdict = commanded.decide(T0).envelope
    assert (verdict.vehicle_speed_mps, verdict.speed_source) == (0.0, "commanded")


def test_a_fast_measured_pod_brakes_where_the_commanded_speed_would_not():
    """A pedestrian standing 1.3 m ahead beside the plan: standing still the pod keeps its option to stop; measured at
    1 m/s it cannot stop before the zone (1 m/s needs 0.5 m to stop plus 0.5 m of reaction), so the envelope stops it."""
    verdicts = {}
    for speed in (0.0, 1.0):
        core = placed(pod_core())
        core.on_yolov8(yolo(T0, person(2.6, 0.6, "7")), T0)
        core.on_odom(odometry(T0, speed), T0)
        verdicts[speed] = core.decide(T0).envelope
    assert verdicts[0.0].state == "keep-option", verdicts[0.0]
    assert verdicts[1.0].state in ("brake", "emergency") and verdicts[1.0].cap_mps < 1.0, verdicts[1.0]


def fed(core: ModulatorCore, t_ns: int) -> ModulatorCore:
    """Fresh pose, plan and perception at ``t_ns``."""
    placed(core, t_ns)
    core.on_yolov8(yolo(t_ns), t_ns)
    return core


def test_no_odometry_stops_the_pod():
    core = fed(pod_core(), T0)
    record = core.decide(T0)
    assert record.stopped == "no-odometry"
    assert core.on_cmd_vel(FORWARD, T0) == m.Twist()


@pytest.mark.parametrize(("age_ns", "stopped"), [(SECOND // 2, None), (SECOND // 2 + 1, "odometry-timeout")])
def test_odometry_older_than_odom_timeout_stops_the_pod(age_ns, stopped):
    core = fed(pod_core(), T0 + age_ns)
    core.on_odom(odometry(T0, 0.2), T0)
    assert core.decide(T0 + age_ns).stopped == stopped
    assert (core.on_cmd_vel(FORWARD, T0 + age_ns) == m.Twist()) == (stopped is not None)


def test_rtabmaps_lost_odometry_is_dropped_and_then_stops_the_pod():
    """rtabmap's odometry, lost, publishes zeros with variance 9999: a standing pod to a naive reader. Dropped; once the
    last good one is older than odom_timeout, the pod stops."""
    core = fed(pod_core(), T0)
    core.on_odom(odometry(T0, 0.2), T0)
    later = T0 + 6 * SECOND // 10
    assert not core.on_odom(odometry(later, 0.0, variance=9999.0), later)
    assert core.dropped["odom"] == 1
    fed(core, later)
    assert core.decide(later).stopped == "odometry-timeout"


def test_odometry_stamps_are_checked():
    core = fed(pod_core(), T0)
    assert not core.on_odom(odometry(T0 - 2 * SECOND, 0.2), T0)
    assert core.stamp_rejected == 1 and core.decide(T0).stopped == "no-odometry"
    assert not core.on_odom(odometry(T0, math.inf), T0)


def test_commanded_speed_source_needs_no_odometry():
    core = fed(pod_core(speed_source="commanded"), T0)
    assert core.decide(T0).stopped is None and "odom" not in core.inputs()


odometry_events = st.tuples(
    st.integers(0, SECOND),  # ns since the previous event
    st.integers(-3 * SECOND // 2, SECOND // 2),  # the stamp's offset from the node's clock
    st.floats(-3.0, 3.0), st.floats(-3.0, 3.0),
    st.sampled_from([0.01, 9999.0]),  # rtabmap's variance: tracking, or lost
    st.booleans(),  # a decision after the message
)


@given(st.lists(odometry_events, max_size=30))
def test_the_odometry_invariant(events):
    """However odometry comes (late, early, lost, fast, reversing), at each decision: no odometry accepted within
    odom_timeout means every nav2 command until the next decision is the zero Twist; else the envelope's speed is
    the latest accepted one's |(vx, vy)|, never below its |vx|. Acceptance is worked out here from the rules."""
    core = pod_core()
    timeout, tolerance = core.config["odom_timeout"] * SECOND, core.config["stamp_tolerance"]
    now, accepted = T0, None  # (measured_ns, speed) of the latest accepted odometry
    for dt, offset, vx, vy, variance, decide in events:
        now += dt
        stamp = now + offset
        core.on_odom(odometry(stamp, vx, vy, variance), now)
        if variance < 9999 and -tolerance["past"] * SECOND <= offset <= tolerance["future"] * SECOND:
            accepted = (min(stamp, now), math.hypot(vx, vy))
        if not decide:
            continue
        fed(core, now)
        core.on_yolov8(yolo(now, person(3.0, 0.8, "7")), now)  # someone beside the plan: the envelope judges a pair
        record = core.decide(now)
        fresh = accepted is not None and now - accepted[0] <= timeout
        assert (record.stopped is None) == fresh
        if not fresh:
            assert core.on_cmd_vel(FORWARD, now) == m.Twist()
        elif record.envelope.vehicle_speed_mps is not None:
            assert record.envelope.vehicle_speed_mps == pytest.approx(accepted[1] if accepted[1] >= 1e-6 else 0.0)


def test_the_nodes_log_speaks_again_after_a_replay(tmp_path, caplog):
    """replay() silences the vehicle_io log while it runs; it set ``logger.level`` directly, which leaves the loggers'
    isEnabledFor cache saying no: every later warning of the process was lost (seen as test_ros_safety's caplog empty)."""
    from vehicle_io.outputs import status
    from vehicle_io.recording import McapRecorder
    from vehicle_io.replay import replay

    core = fed(pod_core(), T0)
    recorder = McapRecorder(tmp_path / "tiny.mcap", core.config)
    recorder.write(core.config["topics"]["odom"], odometry(T0, math.nan), T0)  # replay drops it: a warning, silenced
    recorder.write(core.config["topics"]["status"], status(core.decide(T0)), T0)
    recorder.close(True)
    assert replay(tmp_path / "tiny.mcap").decisions == 1
    pod_core().on_odom(odometry(T0, math.nan), T0)
    assert "dropped a odom message: NaN or infinite values" in caplog.text
