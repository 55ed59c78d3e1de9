"""Issue 13: the node under clock and staleness faults, as a process on loopback DDS driven by an independent participant.

One node run goes through every fault in turn (each phase a second or two): nav2 falling silent, a detection stamped
far in the future, a pose stamped an hour ago, a decision tick that stalls, a plan that stops coming, and the
wall clock stepping back 60 s. The node's process steps its own wall clock (``time.time_ns``, what the transport
reads as the node's clock) and stalls its tick on a signal: the machine's clock is shared and must not be touched.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

pytest.importorskip("cyclonedds")
pytest.importorskip("mcap_ros2")

from test_ros_node import DOMAINS, PERIOD, finish, header, nobody, plan, pose_at  # noqa: E402

from vehicle_io import messages as m  # noqa: E402
from vehicle_io.outputs import TICK_NAME  # noqa: E402
from vehicle_io.peer import Peer  # noqa: E402
from vehicle_io.transport_cyclone import loopback_config  # noqa: E402

FAULTY_NODE = """
import signal, sys, time
real_time_ns, offset = time.time_ns, [0]
time.time_ns = lambda: real_time_ns() + offset[0]  # the node's wall clock, as the transport reads it
signal.signal(signal.SIGUSR1, lambda *_: offset.__setitem__(0, offset[0] - 60_000_000_000))  # the wall clock steps back 60 s
from vehicle_io.node import ChickenSpeedModulator
tick, stall = ChickenSpeedModulator.on_tick, []
signal.signal(signal.SIGUSR2, lambda *_: stall.append(1.0))  # the next decision takes a second
def on_tick(self, now_ns):
    if stall:
        time.sleep(stall.pop())
    return tick(self, now_ns)
ChickenSpeedModulator.on_tick = on_tick
from chicken_traffic.cli import main
sys.exit(main(sys.argv[1:]))
"""
COMMAND = m.Twist(m.Vector3(0.2, 0.0, 0.0), m.Vector3(0.0, 0.0, 0.3))
SETTINGS = ["plan_timeout=0.5", "watchdog_timeout=0.4", "cmd_vel_timeout=0.3"]
"""Shorter than the pod's defaults (5, 1.5, 0.5 s): the same code, a faster test (update_period is 0.1 s here)."""


def walker(t: float, stamp: m.Time | None = None) -> m.Detection3DArray:
    """Pedestrian 42 crossing 1 m ahead of the pod at 0.4 m/s, its detection stamped now (or ``stamp``)."""
    h = header() if stamp is None else m.Header(stamp, "map")
    return m.Detection3DArray(h, [m.Detection3D(h, [], m.BoundingBox3D(m.Pose(m.Point(2.0, -2.0 + 0.4 * t, 0.9))), "42")])


class Phase:
    """Drives the node for ``seconds`` at about 30 Hz and keeps what it published, with the peer's clock."""

    def __init__(self, peer: Peer) -> None:
        self.peer = peer

    def __call__(self, seconds: float, pose=True, plan_=True, detections=None, cmd_vel=True, stale_pose=False) -> dict:
        seen = {"status": [], "cmd_vel_out": [], "diagnostics": []}
        start = time.monotonic()
        while (t := time.monotonic() - start) < seconds:
            if stale_pose:
                self.peer.publish("pose", m.PoseWithCovarianceStamped(m.Header(m.stamp(time.time_ns() - 3600 * 10**9), "map"),
                                                                       m.PoseWithCovariance(m.Pose(m.Point(0.0, 0.0, 0.0)))))
            elif pose:
                self.peer.publish("pose", pose_at(0.0))
            if plan_:
                self.peer.publish("plan", plan())
            self.peer.publish("detections", nobody() if detections is None else detections(t))
            if cmd_vel:
                self.peer.publish("cmd_vel", COMMAND)
            time.sleep(0.03)
            now = time.monotonic() - start
            seen["status"] += [(now, json.loads(s.data)) for s in self.peer.take("status")]
            seen["cmd_vel_out"] += [(now, o) for o in self.peer.take("cmd_vel_out")]
            seen["diagnostics"] += [(now, d) for d in self.peer.take("diagnostics")]
        return seen


@pytest.fixture(scope="module")
def faults():
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("CYCLONEDDS_URI", loopback_config())
        return drive_a_faulty_node()


def drive_a_faulty_node() -> dict:
    domain = next(DOMAINS)
    env = {**os.environ, "CYCLONEDDS_URI": loopback_config(), "PYTHONFAULTHANDLER": "1"}
    sources = ["pedestrian_source=detections", "speed_source=commanded"]  # vision_msgs, no odometry: test_ros_pod runs the pod's
    settings = [arg for setting in [f"update_period={PERIOD}", *SETTINGS, *sources] for arg in ("--set", setting)]
    process = subprocess.Popen([sys.executable, "-c", FAULTY_NODE, "ros-bridge", "--domain-id", str(domain), "--duration", "30",
                                "--seed", "3", *settings], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    peer = Peer(domain)
    phase = Phase(peer)
    seen: dict = {}
    try:
        assert peer.wait_connected(10.0), "the node's endpoints were not discovered on loopback"
        phase(0.5)  # every input fresh
        seen["silent_nav2"] = phase(1.0, cmd_vel=False)  # before any pedestrian: no brake of the envelope repeats its zero
        phase(0.3)
        peer.publish("detections", walker(0.0, stamp=m.Time(sec=2147483000, nanosec=0)))  # one stamped in 2038
        seen["future"] = phase(1.5, detections=walker)
        seen["stale_pose"] = phase(1.5, stale_pose=True)
        phase(0.3)
        process.send_signal(signal.SIGUSR2)
        seen["stall"] = phase(1.5)
        seen["plan_stops"] = phase(1.0, plan_=False)
        phase(0.3)
        process.send_signal(signal.SIGUSR1)
        seen["clock_back"] = phase(1.5)
    finally:
        peer.close()
        process.send_signal(signal.SIGINT)
        seen["returncode"], seen["stderr"] = finish(process, 20.0)
    return seen


def test_a_detection_stamped_in_2038_is_rejected_and_the_pedestrian_stays_tracked(faults):
    statuses = [s for _, s in faults["future"]["status"]]
    assert len(statuses) >= 10, faults["stderr"]
    later = statuses[3:]  # after the first decisions, the walker is tracked at every one
    assert all(s["pedestrian_track"] == "42" and s["reason"] not in ("pedestrian-timeout", "no-pedestrian") for s in later), \
        [s["reason"] for s in statuses]
    assert statuses[-1]["stamp_rejected"] >= 1 and "dropped a detections message: stamp +" in faults["stderr"]


def test_silent_nav2_gets_one_zero_twist_then_silence(faults):
    outputs = faults["silent_nav2"]["cmd_vel_out"]
    late = [(t, o) for t, o in outputs if t > 0.15]  # what was in flight from nav2's last commands has arrived by then
    assert [o for _, o in late] == [m.Twist()], late
    assert late[0][0] < 0.3 + 2 * PERIOD + 0.2, "within cmd_vel_timeout and a decision or two"
    assert any(s["nav2_silent"] for _, s in faults["silent_nav2"]["status"])


def test_a_pose_stamped_an_hour_ago_is_rejected_and_the_pod_stops(faults):
    seen = faults["stale_pose"]
    statuses = [s for _, s in seen["status"]]
    assert statuses[-1].get("stopped") == "pose-timeout"
    assert statuses[-1]["stamp_rejected"] >= statuses[0]["stamp_rejected"] + 20, "every stale pose counted"
    stopped_at = next(t for t, s in seen["status"] if s["stopped"] == "pose-timeout")
    assert stopped_at < 1.0 + 2 * PERIOD + 0.2, "within pose_timeout of the last good pose"
    after = [o for t, o in seen["cmd_vel_out"] if t > stopped_at + 0.05]
    assert after and all(o == m.Twist() for o in after)
    assert "dropped a pose message: stamp -3600." in faults["stderr"]


def test_a_stalled_tick_is_reported_and_stops_the_pod(faults):
    seen = faults["stall"]
    barks = [(t, d.status[0]) for t, d in seen["diagnostics"] if d.status[0].name == TICK_NAME and d.status[0].level == m.DiagnosticStatus.ERROR]
    assert barks, "the watchdog reports the stalled tick on /diagnostics"
    assert barks[0][1].message.startswith("decision tick stalled for 0.")
    first = barks[0][0]
    during = [o for t, o in seen["cmd_vel_out"] if first <= t <= barks[-1][0]]
    assert len(during) >= 3 and all(o == m.Twist() for o in during), "the zero Twist every period while the tick stalls"
    ticks_after = [d for t, d in seen["diagnostics"] if t > barks[-1][0] and d.status[0].name != TICK_NAME]
    assert ticks_after and {kv.key: kv.value for kv in ticks_after[-1].status[2].values}["stalls"] == "1", "the tick runs again"
    assert "decision tick stalled for" in faults["stderr"]


def test_a_plan_that_stops_coming_expires_and_the_pod_stops(faults):
    seen = faults["plan_stops"]
    stopped = [t for t, s in seen["status"] if s.get("stopped") == "plan-timeout"]
    assert stopped and 0.4 <= stopped[0] < 0.5 + 2 * PERIOD + 0.2, "plan_timeout after the last plan (the phase started just after it)"
    assert all(o == m.Twist() for t, o in seen["cmd_vel_out"] if t > stopped[0] + 0.05)


def test_the_wall_clock_stepping_back_does_not_stop_the_tick(faults):
    seen = faults["clock_back"]
    statuses = [s for _, s in seen["status"]]
    assert len(statuses) >= 8, "a decision every 0.1 s goes on"
    stamps = [s["stamp_ns"] for s in statuses]
    assert stamps[-1] < time.time_ns() - 55 * 10**9, "the node's clock did step back"
    # the peer's stamps are now a minute ahead of the node's clock: rejected, so its inputs go stale and the pod stops
    assert statuses[-1]["stamp_rejected"] > statuses[0]["stamp_rejected"] and statuses[-1]["stopped"] is not None
    assert all(o == m.Twist() for t, o in seen["cmd_vel_out"] if t > 1.2)
    assert faults["returncode"] == 0, faults["stderr"]
