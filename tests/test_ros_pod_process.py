"""Issue 14 as processes on loopback DDS: the node with the pod's defaults against a peer with the pod's types, and
against a peer whose detector publishes another type on the node's topic.

Each node runs in its own domain, is stopped with Ctrl-C (SIGINT) once the test has seen what it needs (a few
seconds), and is killed after a timeout.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("cyclonedds")
pytest.importorskip("mcap_ros2")

from test_ros_node import DOMAINS, PERIOD, finish, header, plan, pose_at  # noqa: E402

from vehicle_io import messages as m  # noqa: E402
from vehicle_io.outputs import TOPICS_NAME  # noqa: E402
from vehicle_io.peer import Peer, wait_until  # noqa: E402
from vehicle_io.replay import replay  # noqa: E402
from vehicle_io.transport_cyclone import loopback_config  # noqa: E402

COMMAND = m.Twist(m.Vector3(0.2, 0.0, 0.0), m.Vector3(0.0, 0.0, 0.3))
YOLOV8 = ("detections", "detections_speed")


def start_pod_node(domain: int, record: Path, duration: float, *settings: str) -> subprocess.Popen:
    """The node with the pod's defaults (yolov8, odometry), decisions every 0.1 s."""
    env = {**os.environ, "CYCLONEDDS_URI": loopback_config(), "PYTHONFAULTHANDLER": "1"}
    extra = [arg for setting in [f"update_period={PERIOD}", *settings] for arg in ("--set", setting)]
    return subprocess.Popen([sys.executable, "-m", "chicken_traffic.cli", "ros-bridge", "--domain-id", str(domain), "--duration", str(duration),
                             "--seed", "3", "--record", str(record), *extra], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def yolo_person(velocity: tuple[float, float] = (0.0, 0.0)) -> m.DetectionArray:
    """Pedestrian 42 standing at (0.6, -1.2) in the map frame, as the pod's detector reports it from the camera."""
    detection = m.Detection(class_id=0, class_name="person", score=0.9, id="42",
                            bbox3d=m.YoloBoundingBox3D(m.Pose(m.Point(0.6, -1.2, 0.9)), m.Vector3(0.5, 0.5, 1.8), "map"),
                            velocity=m.Twist(m.Vector3(*velocity, 0.0)))
    return m.DetectionArray(header("camera_color_optical_frame"), [detection])


def odometry(vx: float) -> m.Odometry:
    return m.Odometry(header("odom"), "base_link", twist=m.TwistWithCovariance(m.Twist(m.Vector3(vx, 0.0, 0.0))))


class Scene:
    """Publishes the pod's inputs at about 30 Hz and collects the node's statuses and commands."""

    def __init__(self, peer: Peer) -> None:
        self.peer = peer
        self.statuses: list[dict] = []
        self.commands: list[m.Twist] = []

    def until(self, accept, timeout_s: float, speed: bool = True, odom: bool = True) -> dict | None:
        """Drive until a status ``accept`` takes (returned), at most ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self.peer.publish("pose", pose_at(0.0))
            self.peer.publish("plan", plan())
            self.peer.publish("detections", yolo_person())  # its positions stand still
            if speed:
                self.peer.publish("detections_speed", yolo_person(velocity=(0.0, 0.4)))  # the speed topic says it walks
            if odom:
                self.peer.publish("odom", odometry(0.15))
            self.peer.publish("cmd_vel", COMMAND)
            time.sleep(0.03)
            self.commands += self.peer.take("cmd_vel_out")
            for status in (json.loads(s.data) for s in self.peer.take("status")):
                self.statuses.append(status)
                if accept(status):
                    return status
        return None


@pytest.fixture(scope="module")
def pod_run(tmp_path_factory):
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("CYCLONEDDS_URI", loopback_config())
        record = tmp_path_factory.mktemp("pod") / "pod.mcap"
        domain = next(DOMAINS)
        # a collision course (0.6 m ahead, 0.4 m/s toward the plan): the game's own modulation is pinned, the envelope off
        process = start_pod_node(domain, record, 20.0, "safety=none")
        peer = Peer(domain, yolov8=True)
        scene, seen = Scene(peer), {}
        try:
            assert peer.wait_connected(10.0, pedestrians=YOLOV8, odometry=True), "the node's endpoints were not discovered"
            seen["paired"] = scene.until(lambda s: s["reason"] == "game", 3.0)
            seen["estimated"] = scene.until(lambda s: s["reason"] == "pedestrian-stationary", 2.0, speed=False)
            seen["no_odometry"] = scene.until(lambda s: s["stopped"] == "odometry-timeout", 2.0, speed=False, odom=False)
            scene.until(lambda s: False, 0.2, speed=False, odom=False)  # commands forwarded before that decision arrive
            scene.commands.clear()
            scene.until(lambda s: False, 0.3, speed=False, odom=False)
            seen["blind_commands"] = list(scene.commands)
        finally:
            peer.close()
            process.send_signal(signal.SIGINT)
            seen["returncode"], seen["stderr"] = finish(process, 20.0)
        seen["record"], seen["statuses"] = record, scene.statuses
        return seen


def test_the_pods_detections_drive_games_with_their_reported_velocity(pod_run):
    """0 games before issue 14 (the types never matched); here a game from positions that stand still: the velocity
    is /yolo/detections_speed's, paired by tracking id."""
    game = pod_run["paired"]
    assert game is not None, [s["reason"] for s in pod_run["statuses"]][-20:]
    assert game["pedestrian_track"] == "42" and game["pedestrian_xy"] == [0.6, -1.2] and game["pedestrian_velocity"] == [0.0, 0.4]
    assert game["topics"] == {}, "every subscribed topic has a publisher of its type"


def test_a_silent_speed_topic_falls_back_to_the_estimate(pod_run):
    """The speed topic stops: after speed_slop the velocity is estimated from positions that stand still."""
    estimated = pod_run["estimated"]
    assert estimated is not None and estimated["pedestrian_track"] == "42"
    assert abs(estimated["pedestrian_velocity"][1]) < 0.4 * 0.5, "smoothed down from the last reported velocity"


def test_silent_odometry_stops_the_pod(pod_run):
    assert pod_run["no_odometry"] is not None
    assert pod_run["blind_commands"] and all(c == m.Twist() for c in pod_run["blind_commands"])
    assert pod_run["returncode"] == 0, pod_run["stderr"]


def test_the_pod_recording_replays_and_fits(pod_run):
    """Record/replay and fit read the yolov8 inputs and the odometry like the others; mcap_ros2 decodes them from the
    schemas the recording embeds."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    from chicken_traffic.fit import read_game_info_columns

    first = {}
    with open(pod_run["record"], "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        schemas = {c.topic: reader.get_summary().schemas[c.schema_id].name for c in reader.get_summary().channels.values()}
        for _, channel, _, decoded in reader.iter_decoded_messages(topics=["/yolo/detections_3d", "/yolo/detections_speed", "/rtabmap_odom"]):
            first.setdefault(channel.topic, decoded)
    assert schemas["/yolo/detections_3d"] == schemas["/yolo/detections_speed"] == "yolov8_msgs/msg/DetectionArray"
    assert schemas["/rtabmap_odom"] == "nav_msgs/msg/Odometry"
    assert first["/yolo/detections_3d"].detections[0].bbox3d.center.position.x == pytest.approx(0.6)
    assert first["/yolo/detections_speed"].detections[0].velocity.linear.y == pytest.approx(0.4)
    assert first["/rtabmap_odom"].twist.twist.linear.x == pytest.approx(0.15)
    report = replay(pod_run["record"])
    assert report.decisions >= 10 and report.identical == report.decisions, report.mismatches
    assert report.commands >= 10 and report.identical_commands == report.commands
    assert {"game", "pedestrian-stationary"} <= {row["reason"] for row in report.rows}
    columns = read_game_info_columns(pod_run["record"])
    played = [i for i, interesting in enumerate(columns["interesting"]) if interesting]
    assert played and all(columns["pedestrian_x"][i] == pytest.approx(0.6) for i in played)


def test_a_publisher_of_another_type_is_loud(tmp_path, monkeypatch):
    """A detector publishing vision_msgs/Detection3DArray on /yolo/detections_3d while the node reads the pod's
    yolov8_msgs: DDS never matches them. The node says so once, in its log, status and /diagnostics, names the
    silent /yolo/detections_speed after discovery_timeout, and (hearing no perception) stops the pod."""
    monkeypatch.setenv("CYCLONEDDS_URI", loopback_config())
    domain = next(DOMAINS)
    process = start_pod_node(domain, tmp_path / "mismatch.mcap", 20.0, "discovery_timeout=1.0")
    peer = Peer(domain)  # vision_msgs on /yolo/detections_3d, nothing on /yolo/detections_speed
    wrong = m.Detection3DArray(header(), [m.Detection3D(header(), [], m.BoundingBox3D(m.Pose(m.Point(0.6, -1.2, 0.9))), "42")])
    found: dict = {}
    try:
        def both_named() -> bool:
            for key, message in (("pose", pose_at(0.0)), ("plan", plan()), ("detections", wrong), ("odom", odometry(0.0)), ("cmd_vel", COMMAND)):
                peer.publish(key, message)
            for status in (json.loads(s.data) for s in peer.take("status")):
                found.setdefault("first", status)
                if len(status["topics"]) == 2:
                    found["status"] = status
            found["diagnostics"] = peer.take("diagnostics") or found.get("diagnostics", [])
            found["commands"] = found.get("commands", []) + peer.take("cmd_vel_out")
            return "status" in found

        # the window starts once the node is up (its start-up, a second or more on a busy machine, is not in it);
        # the detections writer is of the other type: DDS never matches it
        assert peer.wait_connected(10.0, pedestrians=(), odometry=True), "the node's endpoints were not discovered"
        assert wait_until(both_named, 3.5, poll_s=0.05), found.get("first")
    finally:
        peer.close()
        process.send_signal(signal.SIGINT)
        returncode, stderr = finish(process, 15.0)
    assert returncode == 0, stderr
    topics = found["status"]["topics"]
    assert set(topics) == {"/yolo/detections_3d", "/yolo/detections_speed"}, "the pose, plan, odometry and cmd_vel publishers match"
    assert "expected yolov8_msgs/msg/DetectionArray, a publisher has vision_msgs/msg/Detection3DArray" in topics["/yolo/detections_3d"]
    assert topics["/yolo/detections_speed"] == "no publisher on /yolo/detections_speed (expected type yolov8_msgs/msg/DetectionArray) 1 s after start-up"
    assert stderr.count("type mismatch on /yolo/detections_3d") == 1 and stderr.count("no publisher on /yolo/detections_speed") == 1, stderr
    assert found["status"]["stopped"] == "no-perception" and not found["status"]["game_played"]
    assert all(c == m.Twist() for c in found["commands"]), "blind: the zero Twist"
    levels = {s.name: s.level for array in found["diagnostics"] for s in array.status}
    assert levels[TOPICS_NAME] == m.DiagnosticStatus.ERROR


def test_a_wrong_writer_beside_the_right_one_is_named_until_it_leaves(tmp_path, monkeypatch):
    """The pod's detector and, beside it, a vision_msgs writer on /yolo/detections_3d: the node names the stray one
    though it hears the right one, and the problem clears (an INFO line) once that writer is deleted."""
    from cyclonedds.domain import DomainParticipant
    from cyclonedds.pub import DataWriter
    from cyclonedds.topic import Topic

    from vehicle_io.transport_cyclone import ROS_DEFAULT_QOS

    monkeypatch.setenv("CYCLONEDDS_URI", loopback_config())
    domain = next(DOMAINS)
    process = start_pod_node(domain, tmp_path / "stray.mcap", 20.0)
    peer = Peer(domain, yolov8=True)
    stray = DomainParticipant(domain)
    writer = DataWriter(stray, Topic(stray, "rt/yolo/detections_3d", m.Detection3DArray, qos=ROS_DEFAULT_QOS), qos=ROS_DEFAULT_QOS)
    scene = Scene(peer)
    try:
        assert peer.wait_connected(10.0, pedestrians=YOLOV8, odometry=True), "the node's endpoints were not discovered"
        named = scene.until(lambda s: "/yolo/detections_3d" in s["topics"], 3.0)
        writer.__del__()
        stray.__del__()
        cleared = scene.until(lambda s: s["topics"] == {}, 3.0)
    finally:
        peer.close()
        process.send_signal(signal.SIGINT)
        returncode, stderr = finish(process, 15.0)
    assert returncode == 0, stderr
    assert named is not None and "a publisher has vision_msgs/msg/Detection3DArray" in named["topics"]["/yolo/detections_3d"]
    assert named["reason"] == "game" or any(s["reason"] == "game" for s in scene.statuses), "the right writer is heard meanwhile"
    assert cleared is not None, scene.statuses[-1]["topics"]
    assert stderr.count("type mismatch on /yolo/detections_3d") == 1
    assert "/yolo/detections_3d has a publisher of yolov8_msgs/msg/DetectionArray now" in stderr
