"""Settings, command-line errors and pedestrian tracking of the ROS 2 node."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("cyclonedds")

from chicken_traffic.cli import main  # noqa: E402
from chicken_traffic.errors import ChickenInputError  # noqa: E402
from vehicle_io.config import default_config, load_config  # noqa: E402
from vehicle_io.tracking import PedestrianTracker  # noqa: E402

POD_YAML = Path(__file__).parent.parent / "vehicle_io" / "pod.yaml"
SECOND = 1_000_000_000


def test_pod_yaml_spells_out_the_defaults():
    assert load_config(POD_YAML) == default_config()


def test_yaml_then_overrides(tmp_path):
    path = tmp_path / "site.yaml"
    path.write_text("topics:\n  cmd_vel: /cmd_vel_nav\ncontroller:\n  u_crash: 3\n")
    config = load_config(path, ["controller.seed=5", "update_period=0.25", "topics.detections=/people"])
    assert config["topics"]["cmd_vel"] == "/cmd_vel_nav" and config["topics"]["detections"] == "/people"
    assert config["topics"]["plan"] == "/plan", "keys not given keep their defaults"
    assert config["controller"] == {**default_config()["controller"], "u_crash": 3, "seed": 5}
    assert config["update_period"] == 0.25


@pytest.mark.parametrize("override, named", [
    ("bogus=1", "unknown ROS setting(s) bogus; allowed: topics, pedestrian_source"),
    ("topics.cmd=/x", "unknown ROS setting(s) topics.cmd; allowed: topics.pose, topics.plan"),
    ("topics.cmd_vel=cmd_vel", "topics.cmd_vel must be an absolute ROS topic name"),
    ("update_period=0", "ROS setting 'update_period' must be a number in (0, 1e+300], got 0"),
    ("pedestrian_timeout=nan", "ROS setting 'pedestrian_timeout' must be a number in (0, 1e+300], got 'nan'"),
    ("velocity_smoothing=1.5", "ROS setting 'velocity_smoothing' must be a number in (0, 1], got 1.5"),
    ("map_frame=", "map_frame must be a non-empty frame id"),
    ("controller.u_crash=-3", "controller setting 'u_crash' must be a number in (0, 1e+300] s, got -3"),
    ("controller.speed=1", "unknown controller setting(s) speed"),
    ("pedestrian_classes=person", "pedestrian_classes must be a list"),
    ("noequals", "expected KEY=VALUE"),
    ("safety=fast", "ROS setting 'safety' must be one of envelope, none, got 'fast'"),
    ("envelope.assumption=reckless", "ROS setting 'envelope.assumption' must be one of walking, worst-case, got 'reckless'"),
    ("envelope.max_decel=0.2", "envelope.max_decel (0.2) must be at least envelope.comfort_decel (0.5)"),
    ("envelope.comfort_decel=0", "ROS setting 'envelope.comfort_decel' must be a number in (0, 1e+300], got 0"),
    ("envelope.stop_margin=-0.1", "ROS setting 'envelope.stop_margin' must be a number in [0, 1e+300], got -0.1"),
    ("envelope.reaction=nan", "ROS setting 'envelope.reaction' must be a number in [0, 1e+300] or None, got 'nan'"),
    ("envelope.brake=1", "unknown ROS setting(s) envelope.brake; allowed: envelope.comfort_decel"),
    ("vehicle.front=2", "vehicle.front (2) must be within vehicle.length (1.5)"),
    ("vehicle.width=0", "ROS setting 'vehicle.width' must be a number in (0, 1e+300], got 0"),
    ("plan_timeout=null", "ROS setting 'plan_timeout' must be a number in (0, 1e+300], got None"),
    ("cmd_vel_timeout=0", "ROS setting 'cmd_vel_timeout' must be a number in (0, 1e+300], got 0"),
    ("stamp_tolerance.future=-0.1", "ROS setting 'stamp_tolerance.future' must be a number in [0, 1e+300], got -0.1"),
    ("stamp_tolerance.past=inf", "ROS setting 'stamp_tolerance.past' must be a number in [0, 1e+300], got 'inf'"),
    ("stamp_tolerance.skew=1", "unknown ROS setting(s) stamp_tolerance.skew; allowed: stamp_tolerance.future, stamp_tolerance.past"),
    ("watchdog_timeout=0.5", "watchdog_timeout (0.5) must be longer than update_period (0.5)"),
    ("pedestrian_radius=true", "ROS setting 'pedestrian_radius' must be a number in (0, 1e+300], got True"),
    ("pedestrian_source=vision", "ROS setting 'pedestrian_source' must be one of yolov8, detections, people, got 'vision'"),
    ("pedestrian_class_names=person", "pedestrian_class_names must be a list of class names"),
    ("speed_source=wheels", "ROS setting 'speed_source' must be one of odometry, commanded, got 'wheels'"),
    ("odom_timeout=0", "ROS setting 'odom_timeout' must be a number in (0, 1e+300], got 0"),
    ("speed_slop=-1", "ROS setting 'speed_slop' must be a number in (0, 1e+300], got -1"),
    ("discovery_timeout=nan", "ROS setting 'discovery_timeout' must be a number in (0, 1e+300], got 'nan'"),
    ("topics.odom=rtabmap_odom", "topics.odom must be an absolute ROS topic name"),
])
def test_bad_settings_name_what_is_wrong(override, named):
    with pytest.raises(ChickenInputError, match=re.escape(named)):
        load_config(None, [override])


def test_bad_yaml_is_one_clear_error(tmp_path):
    broken = tmp_path / "broken.yaml"
    broken.write_text("topics: [unclosed\n")
    with pytest.raises(ChickenInputError, match="not valid YAML"):
        load_config(broken)
    listed = tmp_path / "list.yaml"
    listed.write_text("- a\n- b\n")
    with pytest.raises(ChickenInputError, match="must hold a mapping"):
        load_config(listed)


@pytest.mark.parametrize("argv, message", [
    (["ros-bridge", "--set", "bogus=1"], "unknown ROS setting(s) bogus"),
    (["ros-bridge", "--config", "/nonexistent/pod.yaml"], "No such file or directory"),
    (["ros-bridge", "--duration", "-1"], "--duration must be > 0"),
    (["ros-bridge", "--domain-id", "999"], "ROS domain id must be in 0..232"),
    (["ros-bridge", "--backend", "rclpy"], "rclpy is not importable"),
    (["replay", "/nonexistent/run.mcap"], "No such file or directory"),
])
def test_cli_errors_are_one_line_and_exit_2(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_a_bad_cyclone_configuration_is_one_line(monkeypatch, capsys):
    monkeypatch.setenv("CYCLONEDDS_URI", "<CycloneDDS><Domain><General><Interfaces><NetworkInterface name='nonexistent0'/>"
                                         "</Interfaces></General></Domain></CycloneDDS>")
    assert main(["ros-bridge", "--domain-id", "231", "--duration", "1"]) == 2
    err = capsys.readouterr().err
    assert "Cyclone DDS could not start on domain 231" in err and "CYCLONEDDS_URI" in err and err.count("\n") == 1


def test_replay_rejects_files_that_are_not_ros_bridge_recordings(tmp_path, capsys):
    for content in ("not an mcap file", "junk"):  # shorter than MCAP's 8-byte magic too
        text = tmp_path / "notes.mcap"
        text.write_text(content)
        assert main(["replay", str(text)]) == 2
        assert "not an MCAP file" in capsys.readouterr().err
    from mcap.writer import Writer

    foreign = tmp_path / "foreign.mcap"
    with foreign.open("wb") as stream:
        writer = Writer(stream)
        writer.start()
        channel = writer.register_channel("/chatter", "json", writer.register_schema("x", "jsonschema", b"{}"))
        writer.add_message(channel, 1, b"{}", 1)
        writer.finish()
    assert main(["replay", str(foreign)]) == 2
    assert "not a chicken-traffic ros-bridge recording" in capsys.readouterr().err


def test_help_stays_light():
    """`chicken-traffic --help` lists ros-bridge and replay without importing DDS, MCAP or YAML."""
    code = ("import sys; from chicken_traffic.cli import build_parser; build_parser().format_help(); "
            "print(sorted(m for m in ('cyclonedds', 'mcap', 'rosbags', 'yaml', 'vehicle_io.node') if m in sys.modules))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert result.stdout.strip() == "[]", result.stderr


def test_velocity_from_successive_positions_is_smoothed():
    tracker = PedestrianTracker(smoothing=0.5, gate=1.0, forget_after_ns=10 * SECOND)
    tracker.update([("3", 0.0, 0.0)], 0, 0)
    assert tracker.tracks["3"].velocity is None, "one position gives no velocity"
    tracker.update([("3", 0.0, 0.1)], SECOND // 10, SECOND // 10)
    assert tracker.tracks["3"].velocity == pytest.approx((0.0, 1.0))
    tracker.update([("3", 0.0, 0.1)], 2 * SECOND // 10, 2 * SECOND // 10)  # stood still for 0.1 s
    assert tracker.tracks["3"].velocity == pytest.approx((0.0, 0.5))
    tracker.update([("3", 5.0, 5.0)], SECOND // 10, 3 * SECOND // 10)  # stamped before the last: no new motion
    assert tracker.tracks["3"].position == (0.0, 0.1)
    assert tracker.tracks["3"].seen_ns == 3 * SECOND // 10, "but the pedestrian is still there: the track is refreshed"


def test_a_detection_stamped_ahead_does_not_hide_the_detections_after_it():
    """Issue 13: one detection stamped far ahead (sec = 2147483000), then ordinary ones at 10 Hz. Each one after it is
    stamped before it, so none measures motion, but every one shows the pedestrian there: fresh all along."""
    tracker = PedestrianTracker(smoothing=0.5, gate=1.0, forget_after_ns=10 * SECOND)
    tracker.update([("3", 0.0, 0.0)], 2147483000 * SECOND, 0)
    for tick in range(1, 31):
        t = tick * SECOND // 10
        tracker.update([("3", 0.0, 0.04 * tick)], t, t)
        assert list(tracker.fresh(t + SECOND // 2, SECOND)) == ["3"], tick
    assert tracker.tracks["3"].seen_ns == 3 * SECOND


def test_detections_without_id_continue_the_nearest_track_within_the_gate():
    tracker = PedestrianTracker(smoothing=1.0, gate=0.5, forget_after_ns=SECOND)
    tracker.update([("", 0.0, 0.0), ("", 3.0, 0.0)], 0, 0)
    tracker.update([("", 3.0, 0.2), ("", 0.1, 0.0)], SECOND // 2, SECOND // 2)
    velocities = sorted(t.velocity for t in tracker.tracks.values())
    assert len(tracker.tracks) == 2 and velocities == [pytest.approx((0.0, 0.4)), pytest.approx((0.2, 0.0))]
    tracker.update([("", 9.0, 9.0)], SECOND, SECOND)  # beyond the gate of both: a new track
    assert len(tracker.tracks) == 3
    tracker.update([("7", 0.0, 0.0)], 3 * SECOND, 3 * SECOND)  # the others are forgotten after forget_after_ns
    assert list(tracker.tracks) == ["7"]
    assert list(tracker.fresh(3 * SECOND + SECOND // 2, SECOND // 4)) == []


WITHOUT_ROS_EXTRA = """
import sys
for name in ("cyclonedds", "mcap", "mcap_ros2", "rosbags"):  # as if the ros extra were not installed
    sys.modules[name] = None
from chicken_traffic.cli import main
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.parametrize("command, missing", [
    (["fit", "{mcap}", "--out", "{out}"], "mcap"),
    (["ros-bridge", "--duration", "1"], "cyclonedds"),
    (["replay", "{mcap}"], "cyclonedds"),
])
def test_without_the_ros_extra_each_command_says_in_one_line_what_to_install(tmp_path, command, missing):
    """Issue 13: these were ModuleNotFoundError tracebacks (the CLI's report_missing_extras now names the extra)."""
    recording = tmp_path / "run.mcap"
    recording.write_bytes(b"\x89MCAP0\r\n")
    arguments = [part.format(mcap=recording, out=tmp_path / "out") for part in command]
    result = subprocess.run([sys.executable, "-c", WITHOUT_ROS_EXTRA, *arguments], capture_output=True, text=True, timeout=60)
    assert result.returncode == 2
    assert result.stderr == f"chicken-traffic {command[0]}: error: {missing} is not installed; install it with pip install 'chicken-traffic[ros]'\n"


def test_the_pods_stack_is_the_default():
    """Issue 14: the pod's yolov8_msgs detections and rtabmap odometry, as its own chicken node subscribes them."""
    config = default_config()
    assert (config["pedestrian_source"], config["speed_source"], config["pedestrian_class_names"]) == ("yolov8", "odometry", ["person"])
    assert (config["topics"]["detections"], config["topics"]["detections_speed"], config["topics"]["odom"]) == (
        "/yolo/detections_3d", "/yolo/detections_speed", "/rtabmap_odom")
