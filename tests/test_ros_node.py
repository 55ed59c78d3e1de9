"""The node as a process on loopback DDS, driven by an independent participant; then its recording and replay.

Each test uses its own DDS domain and a loopback-only Cyclone configuration; every node process
has a --duration and is killed after a timeout, so nothing outlives a failing test.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import signal
import subprocess
import sys
import time
import zlib
from pathlib import Path

import pytest

pytest.importorskip("cyclonedds")
pytest.importorskip("mcap_ros2")

from vehicle_io import messages as m  # noqa: E402
from vehicle_io.peer import Peer, wait_until  # noqa: E402
from vehicle_io.recording import Recording, read_recording  # noqa: E402
from vehicle_io.replay import replay  # noqa: E402
from vehicle_io.transport_cyclone import loopback_config  # noqa: E402

FIRST_DOMAIN, LAST_DOMAIN = 150, 232
"""DDS domains the tests take, one each, apart from a real ROS graph's 0; 232 is the last whose ports fit
Cyclone's default mapping (domain 233 asks for port 65660)."""
# started apart per suite (concurrent suites on one machine: the pid, or pytest-xdist's id of the run), and under
# pytest-xdist each worker in its own share of the range (a suite takes about ten), wrapped within the range
_SPAN = LAST_DOMAIN - FIRST_DOMAIN + 1
_SUITE = zlib.crc32(os.environ["PYTEST_XDIST_TESTRUNUID"].encode()) if os.environ.get("PYTEST_XDIST_TESTRUNUID") else os.getpid()
_WORKER, _WORKERS = int(os.environ.get("PYTEST_XDIST_WORKER", "gw0")[2:]), int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
DOMAINS = (FIRST_DOMAIN + ((_SUITE % 16) * 5 + _WORKER * (_SPAN // _WORKERS) + i) % _SPAN for i in itertools.count())
PERIOD = 0.1  # decisions every 0.1 s instead of 0.5 s: the same code, a faster test
COMMAND = m.Twist(m.Vector3(0.2, 0.0, 0.0), m.Vector3(0.0, 0.0, 0.3))


def start_node(domain: int, record: Path, duration: float, *extra: str, domain_from_env: bool = False) -> subprocess.Popen:
    env = {**os.environ, "CYCLONEDDS_URI": loopback_config(), "PYTHONFAULTHANDLER": "1"}
    arguments = ["--domain-id", str(domain)]
    if domain_from_env:
        env["ROS_DOMAIN_ID"], arguments = str(domain), []
    # vision_msgs detections and no odometry, the sources before the pod's (issue 14; tests/test_ros_pod.py runs those)
    sources = ["--set", "pedestrian_source=detections", "--set", "speed_source=commanded"]
    command = [sys.executable, "-m", "chicken_traffic.cli", "ros-bridge", *arguments, "--duration", str(duration),
               "--seed", "3", "--record", str(record), "--set", f"update_period={PERIOD}", *sources, *extra]
    return subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def finish(process: subprocess.Popen, timeout_s: float) -> tuple[int, str]:
    try:
        _, stderr = process.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:  # with PYTHONFAULTHANDLER, SIGABRT prints where the node hung
        process.send_signal(signal.SIGABRT)
        try:
            _, stderr = process.communicate(timeout=5.0)
        except subprocess.TimeoutExpired:
            process.kill()
            _, stderr = process.communicate()
    return process.returncode, stderr


def header(frame: str = "map") -> m.Header:
    return m.Header(m.stamp(time.time_ns()), frame)


def pose_at(x: float, y: float = 0.0, frame: str = "map") -> m.PoseWithCovarianceStamped:
    return m.PoseWithCovarianceStamped(header(frame), m.PoseWithCovariance(m.Pose(m.Point(x, y, 0.0))))


PLAN = [(0.1 * i, 0.0) for i in range(60)]


def plan(frame: str = "map") -> m.Path:
    h = header(frame)
    return m.Path(h, [m.PoseStamped(h, m.Pose(m.Point(x, y, 0.0))) for x, y in PLAN])


def nobody() -> m.Detection3DArray:
    return m.Detection3DArray(header(), [])


def pedestrian_at(x: float, y: float) -> m.Detection3DArray:
    h = header()
    return m.Detection3DArray(h, [m.Detection3D(h, [], m.BoundingBox3D(m.Pose(m.Point(x, y, 0.9))), "42")])


def statuses(peer: Peer) -> list[dict]:
    return [json.loads(s.data) for s in peer.take("status")]


def wait_status(peer: Peer, accept, timeout_s: float = 3.0) -> dict | None:
    message = peer.wait_for("status", lambda s: accept(json.loads(s.data)), timeout_s)
    return None if message is None else json.loads(message.data)


def forwarded(peer: Peer, command: m.Twist, timeout_s: float = 2.0) -> m.Twist | None:
    peer.take("cmd_vel_out")
    peer.publish("cmd_vel", command)
    return peer.wait_for("cmd_vel_out", lambda _: True, timeout_s)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """One node run through every situation; returns what the peer saw and the recording's path."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("CYCLONEDDS_URI", loopback_config())  # this process's participant: loopback too
        return drive_a_node(tmp_path_factory.mktemp("ros") / "run.mcap")


def drive_a_node(record: Path) -> dict:
    domain = next(DOMAINS)
    # The scene below is a collision course (both reach (0.6, 0) together, the crossing under the pod's nose):
    # these tests pin the game's own modulation, so the envelope, which stops it, is off (test_ros_envelope pins it).
    process = start_node(domain, record, 9.0, "--set", "safety=none", domain_from_env=True)
    peer = Peer(domain)
    seen: dict = {}
    try:
        assert peer.wait_connected(10.0), "the node's endpoints were not discovered on loopback"
        seen["no_pose"] = wait_status(peer, lambda s: s["reason"] == "no-pose")
        seen["no_pose_command"] = forwarded(peer, COMMAND)

        peer.publish("pose", pose_at(0.0))
        peer.publish("plan", plan())
        seen["no_perception"] = wait_status(peer, lambda s: s["stopped"] == "no-perception")
        seen["no_perception_command"] = forwarded(peer, COMMAND)
        peer.publish("detections", nobody())
        seen["no_pedestrian"] = wait_status(peer, lambda s: s["reason"] == "no-pedestrian" and s["stopped"] is None)
        seen["no_pedestrian_command"] = forwarded(peer, COMMAND)

        # Vehicle along x at 0.2 m/s, pedestrian along y at 0.4 m/s: both reach (0.6, 0) after 3 s.
        statuses(peer)
        peer.take("cmd_vel_out")
        phase, games, outputs, start = [], [], [], time.monotonic()
        # Until enough games and a SLOW command are seen (fewer periods on a loaded machine), at most 2.5 s.
        while (t := time.monotonic() - start) < 2.5 and (len(games) < 8 or 0.1 not in {o.linear.x for o in outputs}):
            peer.publish("pose", pose_at(0.2 * t))
            peer.publish("plan", plan())  # nav2 replans: within plan_timeout however long the phases take
            peer.publish("detections", pedestrian_at(0.6, -1.2 + 0.4 * t))
            peer.publish("cmd_vel", COMMAND)
            time.sleep(0.03)
            phase += statuses(peer)
            games = [s for s in phase if s["reason"] == "game"]
            outputs += peer.take("cmd_vel_out")
        seen["phase"], seen["games"], seen["game_outputs"] = phase, games, outputs
        seen["reverse"] = forwarded(peer, m.Twist(m.Vector3(-0.3, 0.0, 0.0), m.Vector3(0.0, 0.0, 0.2)))
        seen["game_infos"] = peer.take("game_info")
        seen["markers"] = peer.take("marker")

        peer.publish("pose", pose_at(math.nan))
        peer.publish("plan", plan(frame="odom"))
        peer.publish("cmd_vel", m.Twist(m.Vector3(math.nan, 0.0, 0.0), m.Vector3()))
        for key, message in (("pose", pose_at(0.5)), ("plan", plan()), ("detections", nobody())):  # fresh inputs besides
            peer.publish(key, message)
        seen["after_drops"] = wait_status(peer, lambda s: s["dropped"] >= 3)
        seen["after_drops_command"] = forwarded(peer, COMMAND)

        peer.publish("detections", nobody())
        peer.publish("pose", pose_at(5e7))  # finite, accepted; the controller rejects it: an error, SLOW
        seen["error"] = wait_status(peer, lambda s: s["reason"] == "error")
        seen["error_command"] = forwarded(peer, COMMAND)
    finally:
        peer.close()
        seen["returncode"], seen["stderr"] = finish(process, 20.0)
    seen["record"] = record
    return seen


def test_without_pose_or_perception_the_pod_stops_and_with_nobody_in_sight_nav2_passes(run):
    assert run["no_pose"] is not None and (run["no_pose"]["action"], run["no_pose"]["stopped"]) == ("FAST", "no-pose")
    assert run["no_pose_command"] == m.Twist()
    assert run["no_perception"] is not None and run["no_perception_command"] == m.Twist()
    assert run["no_pedestrian"] is not None and run["no_pedestrian"]["vehicle_xy"] == [0.0, 0.0]
    assert run["no_pedestrian_command"] == COMMAND


def test_games_are_played_and_modulate_the_command(run):
    games = run["games"]
    assert len(games) >= 3, [s["reason"] for s in run["phase"]]
    assert all(g["game_played"] and g["pedestrian_track"] == "42" and g["conflict_point"] == pytest.approx([0.6, 0.0], abs=1e-6) for g in games)
    assert all(g["speed_multiplier"] == (0.5 if g["action"] == "SLOW" else 1.0) for g in games)
    speeds = {round(o.linear.x, 9) for o in run["game_outputs"]}
    assert speeds <= {0.2, 0.1} and 0.1 in speeds, "SLOW halves nav2's speed; never anything faster"
    assert all(o.angular == COMMAND.angular for o in run["game_outputs"])
    assert run["reverse"] == m.Twist(m.Vector3(-0.3, 0.0, 0.0), m.Vector3(0.0, 0.0, 0.2))


def test_game_info_and_marker_describe_the_game(run):
    played = [g for g in run["game_infos"] if g.game_played]
    assert played and all(g.header.frame_id == "map" for g in played)
    assert all(0 < g.player1yieldprob < 1 and 0 < g.player2yieldprob < 1 and g.player1discrete > 0 for g in played)
    assert all(g.player2_pose.position.x == pytest.approx(0.6) for g in played)
    spheres = [k for k in run["markers"] if k.action == m.Marker.ADD]
    assert spheres and all(k.type == m.Marker.SPHERE and k.pose.position.x == pytest.approx(0.6, abs=1e-6) for k in spheres)


def test_malformed_messages_are_dropped_and_the_node_goes_on(run):
    assert run["after_drops"] is not None
    assert run["after_drops_command"] is not None and run["after_drops_command"].linear.x in (0.2, 0.1)
    assert "dropped a pose message: NaN" in run["stderr"] and "dropped a plan message: frame 'odom'" in run["stderr"]


def test_an_exception_in_the_decision_code_is_slow_and_counted(run):
    assert run["error"]["action"] == "SLOW" and run["error"]["errors"] >= 1
    assert run["error_command"].linear.x == pytest.approx(0.1)
    assert run["returncode"] == 0, run["stderr"]
    assert "decision failed, SLOW for this period: ChickenInputError" in run["stderr"]


def test_recording_has_every_topic_and_opens_with_mcap_ros2(run):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    topics = {}
    with open(run["record"], "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        for _, channel, _, decoded in reader.iter_decoded_messages():  # decoded from the embedded schema text alone
            topics.setdefault(channel.topic, decoded)
    assert set(topics) == {"/localization_pose", "/plan", "/yolo/detections_3d", "/cmd_vel", "/cmd_vel_chicken_modulated",
                           "/chicken_game_info", "/chicken_conflict_marker", "/chicken_game_status", "/diagnostics"}
    assert topics["/plan"].poses[5].pose.position.x == pytest.approx(0.5)
    found = Recording()
    list(read_recording(run["record"], found))
    assert found.complete and not found.truncated and found.config["controller"]["seed"] == 3


def test_replay_with_the_recorded_seed_is_identical(run):
    report = replay(run["record"])
    assert report.decisions >= 40 and report.identical == report.decisions
    assert report.commands >= 20 and report.identical_commands == report.commands
    assert any(row["reason"] == "game" for row in report.rows)


def test_replay_with_another_seed_changes_only_the_draws(run):
    reports = [replay(run["record"], seed=seed) for seed in range(11, 16)]
    for report in reports:
        assert report.same_game == report.decisions
    assert any(r.same_action < r.decisions for r in reports), "a different seed draws some actions differently"


def test_replay_command_reports_and_plots(run, tmp_path):
    result = subprocess.run([sys.executable, "-m", "chicken_traffic.cli", "replay", str(run["record"]), "--json", "--out", str(tmp_path)],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    report = json.loads(result.stdout[: result.stdout.rindex("}") + 1])
    assert report["agreement"] == 1.0 and report["decisions"] >= 40
    assert all((tmp_path / name).stat().st_size > 0 for name in ("decisions.csv", "replay.png", "replay.svg"))


def test_a_recording_cut_short_still_replays(run, tmp_path):
    data = run["record"].read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    report = replay(cut)
    assert report.truncated and not report.complete
    assert 0 < report.decisions and report.identical == report.decisions


def test_ctrl_c_ends_the_node_and_keeps_the_recording(tmp_path):
    domain = next(DOMAINS)
    record = tmp_path / "interrupted.mcap"
    process = start_node(domain, record, 30.0)
    try:
        assert wait_until(lambda: record.exists() and record.stat().st_size > 0, 10.0)
        time.sleep(1.0)
        process.send_signal(signal.SIGINT)
    finally:
        returncode, stderr = finish(process, 15.0)
    assert returncode == 0, stderr
    assert "stopped (interrupted)" in stderr
    found = Recording()
    statuses_recorded = [r for r in read_recording(record, found) if r.topic == "/chicken_game_status"]
    assert statuses_recorded and not found.complete and not found.truncated
    assert replay(record).agreement == 1.0


def test_the_penalty_fit_reads_the_recorded_game_info(run):
    """The fitting tool's reader (chicken_traffic.fit) takes our /chicken_game_info as the pod's."""
    from chicken_traffic.fit import read_game_info_columns

    columns = read_game_info_columns(run["record"])
    played = [i for i, interesting in enumerate(columns["interesting"]) if interesting]
    assert len(played) >= 3 and len(columns["time_s"]) >= 40
    assert all(columns["pedestrian_boxes"][i] > 0 and columns["pedestrian_x"][i] == pytest.approx(0.6) for i in played)


def test_people_with_velocities_drive_the_node(tmp_path, monkeypatch):
    """pedestrian_source: people -- the node takes people_msgs/People and plays from the velocities it carries."""
    monkeypatch.setenv("CYCLONEDDS_URI", loopback_config())
    domain = next(DOMAINS)
    record = tmp_path / "people.mcap"
    process = start_node(domain, record, 4.0, "--set", "pedestrian_source=people")
    peer = Peer(domain)
    try:
        assert peer.wait_connected(10.0, pedestrians=("people",))
        people = m.People(header(), [m.Person("ana", m.Point(0.6, -1.2, 0.0), m.Point(0.0, 0.4, 0.0))])

        def game() -> dict | None:
            peer.publish("pose", pose_at(0.0))
            peer.publish("plan", plan())
            peer.publish("people", people)
            return wait_status(peer, lambda s: s["reason"] == "game", 0.3)

        assert wait_until(lambda: game() is not None, 3.0)
    finally:
        peer.close()
        returncode, stderr = finish(process, 15.0)
    assert returncode == 0, stderr
    report = replay(record)
    assert report.decisions > 10 and report.identical == report.decisions
    assert any(row["reason"] == "game" for row in report.rows)


# -- recordings read in part, and the ros extra (issue 13) ---------------------------------------------------------

def records_until_unreadable(path: Path) -> list:
    """mcap's own stream reader over ``path``, stopped at the first record it cannot read (a second way to count)."""
    from mcap.stream_reader import StreamReader

    records = []
    with open(path, "rb") as stream:
        try:
            records.extend(StreamReader(stream).records)
        except Exception:  # noqa: BLE001 -- where a cut file ends
            pass
    return records


def test_a_node_killed_with_sigkill_leaves_a_recording_that_fit_and_replay_read(tmp_path, monkeypatch):
    """fit said RecordLengthLimitExceeded (its reader wanted the summary a killed node never writes); replay read it."""
    from mcap.records import Channel, Message

    from chicken_traffic.fit import read_game_info_columns

    monkeypatch.setenv("CYCLONEDDS_URI", loopback_config())
    record = tmp_path / "killed.mcap"
    process = start_node(next(DOMAINS), record, 30.0)
    try:
        assert wait_until(lambda: record.exists() and record.stat().st_size > 3000, 15.0), "a first chunk written"
        process.kill()
    finally:
        finish(process, 10.0)
    records = records_until_unreadable(record)
    game_info_channels = {r.id for r in records if isinstance(r, Channel) and r.topic == "/chicken_game_info"}
    status_channels = {r.id for r in records if isinstance(r, Channel) and r.topic == "/chicken_game_status"}
    expected = sum(isinstance(r, Message) and r.channel_id in game_info_channels for r in records)
    assert expected > 0
    with pytest.warns(UserWarning, match="cut short"):
        columns = read_game_info_columns(record)
    assert len(columns["time_s"]) == expected
    report = replay(record)
    assert report.truncated and not report.complete and "cut short" in report.lost
    assert report.decisions == sum(isinstance(r, Message) and r.channel_id in status_channels for r in records)
    assert report.identical == report.decisions


def test_a_damaged_recording_replays_what_is_readable_without_a_traceback(run, tmp_path):
    """replay of a file with a damaged chunk was a ZstdError traceback: it skips that chunk and says so."""
    from mcap.reader import make_reader
    from mcap.records import Channel, Chunk, Message
    from mcap.stream_reader import StreamReader, breakup_chunk

    with open(run["record"], "rb") as stream:
        chunks = sorted(make_reader(stream).get_summary().chunk_indexes, key=lambda c: c.chunk_start_offset)
    assert len(chunks) >= 2
    victim = chunks[-2] if len(chunks) >= 3 else chunks[-1]
    with open(run["record"], "rb") as stream:  # the statuses of every other chunk, counted from the intact file
        opened = [breakup_chunk(r) for r in StreamReader(stream, emit_chunks=True).records if isinstance(r, Chunk)]
    status = {r.id for records in opened for r in records if isinstance(r, Channel) and r.topic == "/chicken_game_status"}
    counts = [sum(isinstance(r, Message) and r.channel_id in status for r in records) for records in opened]
    data = bytearray(run["record"].read_bytes())
    middle = victim.chunk_start_offset + victim.chunk_length // 2
    data[middle: middle + 16] = bytes(16)
    damaged = tmp_path / "damaged.mcap"
    damaged.write_bytes(bytes(data))
    report = replay(damaged)
    assert report.decisions == sum(counts) - counts[chunks.index(victim)]
    assert report.lost == f"1 damaged chunk(s) of {victim.compressed_size:,} bytes skipped"
    result = subprocess.run([sys.executable, "-m", "chicken_traffic.cli", "replay", str(damaged)], capture_output=True, text=True, timeout=60)
    assert result.returncode in (0, 1) and "Traceback" not in result.stderr, result.stderr
    assert f"lost            1 damaged chunk(s) of {victim.compressed_size:,} bytes skipped" in result.stdout
