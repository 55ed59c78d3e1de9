"""ROS 2 node latency on loopback DDS: nav2's cmd_vel in, the modulated Twist out; decision-period jitter.

Target (issue 5): p99 latency under 5 ms from an incoming cmd_vel to the modulated Twist.
Baseline in the same run: a bare relay on the same transport (take the Twist, publish it back,
nothing else), so the ratio is what the node's decision state, modulation and recording cost.
Latency is end to end as the motor driver sees it: the client's publish to its receipt of the
output, two DDS deliveries on loopback. "in node" is the node's own take-to-publish time, from
its recording. Jitter: |interval between decisions - update period| from the decisions' stamps.
"decide()" is one decision's own time in process (the game and the safety envelope, no DDS), with
one and with ten pedestrians.

Run: ``.venv/bin/python benchmarks/bench_ros.py [--seconds 20] [--rate 50]``. Processes talk on
domain 199 (``--domain-id``) with a loopback-only Cyclone configuration; each ends by itself.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from vehicle_io import messages as m
from vehicle_io.transport_cyclone import CycloneTransport, loopback_config

PERIOD_S = 0.5


def serve_relay(domain: int, seconds: float) -> None:
    """The baseline: the node's transport forwarding /cmd_vel unchanged, with no decision code."""
    transport = CycloneTransport(domain)
    publish = transport.publisher("/cmd_vel_chicken_modulated", m.Twist)
    transport.subscribe("/cmd_vel", m.Twist, publish)
    transport.spin(PERIOD_S, lambda _now: None, seconds)
    transport.close()


def pedestrian_at(t: float, x: float = 4.0) -> m.Pose:
    """The scene's pedestrian at ``t`` s: crossing the plan at ``x`` at 0.4 m/s, 8 m away at the start."""
    return m.Pose(m.Point(x, -8.0 + 0.4 * t, 0.9))


def decision_times(pedestrians: int, count: int = 1000) -> list[int]:
    """``ModulatorCore.decide`` timed in process on the scene with ``pedestrians`` crossing (ns per call)."""
    from vehicle_io.config import default_config
    from vehicle_io.core import ModulatorCore

    config = default_config()
    config["controller"]["seed"] = 0
    config.update(pedestrian_source="detections", speed_source="commanded")  # the scene's vision_msgs detections, no odometry
    core = ModulatorCore(config)
    start = time.time_ns()
    header = m.Header(m.stamp(start), "map")
    poses = [m.PoseStamped(header, m.Pose(m.Point(0.1 * i, 0.0, 0.0))) for i in range(100)]
    times = []
    for step in range(count):
        now = start + step * 100_000_000
        t = (step * 0.1) % 8.0
        header = m.Header(m.stamp(now), "map")
        core.on_plan(m.Path(header, poses), now)  # nav2 replans: the plan never reaches plan_timeout
        core.on_pose(m.PoseWithCovarianceStamped(header, m.PoseWithCovariance(m.Pose(m.Point(0.2 * t, 0.0, 0.0)))), now)
        detections = [m.Detection3D(header, [], m.BoundingBox3D(pedestrian_at(t, 4.0 + 0.5 * k)), str(k)) for k in range(pedestrians)]
        core.on_detections(m.Detection3DArray(header, detections), now)
        core.on_cmd_vel(m.Twist(m.Vector3(0.2, 0.0, 0.0)), now)
        begin = time.perf_counter_ns()
        core.decide(now)
        times.append(time.perf_counter_ns() - begin)
    return times


def percentile_ms(samples_ns: list[int], q: float) -> float:
    return float(np.percentile(np.asarray(samples_ns), q)) / 1e6 if samples_ns else math.nan


class Client:
    """nav2, localisation and the detector in one: a scene with a game, and timed cmd_vel round trips."""

    def __init__(self, domain: int) -> None:
        from cyclonedds.core import InstanceState, ReadCondition, SampleState, ViewState, WaitSet

        from vehicle_io.peer import Peer

        self.peer = Peer(domain)
        reader = self.peer.readers["cmd_vel_out"]
        self.waitset = WaitSet(self.peer.participant)
        self.condition = ReadCondition(reader, SampleState.Any | ViewState.Any | InstanceState.Any)
        self.waitset.attach(self.condition)

    def wait_for_node(self, timeout_s: float) -> bool:
        from vehicle_io.peer import wait_until

        return wait_until(lambda: self.peer.writers["cmd_vel"].get_publication_matched_status().current_count > 0
                          and self.peer.readers["cmd_vel_out"].get_subscription_matched_status().current_count > 0, timeout_s)

    def scene(self, t: float) -> None:
        """Vehicle along x at 0.2 m/s, a pedestrian crossing at x = 4 m at 0.4 m/s, both arriving together (looping):
        a game every period; the pod's front stays at least 0.95 m from the conflict zone, so the safety envelope is
        evaluated every period but keeps the option to stop and never stops it (every command comes back)."""
        t = t % 8.0
        header = m.Header(m.stamp(time.time_ns()), "map")
        self.peer.publish("pose", m.PoseWithCovarianceStamped(header, m.PoseWithCovariance(m.Pose(m.Point(0.2 * t, 0.0, 0.0)))))
        if int(t * 10) % 10 == 0:
            self.peer.publish("plan", m.Path(header, [m.PoseStamped(header, m.Pose(m.Point(0.1 * i, 0.0, 0.0))) for i in range(100)]))
        self.peer.publish("detections", m.Detection3DArray(header, [m.Detection3D(header, [], m.BoundingBox3D(pedestrian_at(t)), "1")]))

    def round_trip_ns(self, sequence: int) -> int | None:
        """Publish one cmd_vel (its angular.z carries ``sequence``: angular is never modulated) and time its output."""
        command = m.Twist(m.Vector3(0.2, 0.0, 0.0), m.Vector3(0.0, 0.0, float(sequence)))
        start = time.perf_counter_ns()
        self.peer.publish("cmd_vel", command)
        deadline = start + 200_000_000
        while (now := time.perf_counter_ns()) < deadline:
            self.waitset.wait(deadline - now)
            for output in self.peer.take("cmd_vel_out"):
                if output.angular.z == sequence:
                    return time.perf_counter_ns() - start
        return None

    def measure(self, seconds: float, rate_hz: float, with_scene: bool) -> tuple[list[int], list[int], int]:
        """Round-trip latencies, decision stamps, lost commands over ``seconds`` at ``rate_hz``."""
        latencies, stamps, lost = [], [], 0
        start = time.monotonic()
        sequence = 0
        while (t := time.monotonic() - start) < seconds:
            if with_scene and sequence % max(1, int(rate_hz / 10)) == 0:
                self.scene(t)
            sequence += 1
            latency = self.round_trip_ns(sequence)
            lost += latency is None
            if latency is not None:
                latencies.append(latency)
            stamps += [json.loads(s.data)["stamp_ns"] for s in self.peer.take("status")]
            time.sleep(max(0.0, sequence / rate_hz - (time.monotonic() - start)))
        return latencies, stamps, lost

    def close(self) -> None:
        self.waitset.detach(self.condition)
        for entity in (self.condition, self.waitset):
            entity.__del__()
        self.peer.close()


def in_node_latencies(recording: Path) -> list[int]:
    """Take-to-publish times inside the node: each /cmd_vel's log time to its output's."""
    from vehicle_io.recording import Recording, read_recording

    outputs: dict[float, int] = {}
    inputs: dict[float, int] = {}
    for message in read_recording(recording, Recording()):
        if message.topic in ("/cmd_vel", "/cmd_vel_chicken_modulated"):
            key = message.decode().angular.z
            (inputs if message.topic == "/cmd_vel" else outputs)[key] = message.log_time_ns
    return [outputs[k] - inputs[k] for k in inputs if k in outputs]


def run_variant(name: str, command: list[str], domain: int, args: argparse.Namespace, with_scene: bool) -> dict:
    env = {**os.environ, "CYCLONEDDS_URI": loopback_config()}
    process = subprocess.Popen(command, env=env, stderr=subprocess.PIPE, text=True)
    client = Client(domain)
    try:
        if not client.wait_for_node(15.0):
            raise SystemExit(f"{name}: the process's endpoints were not discovered")
        client.measure(1.0, args.rate, with_scene)  # warm-up: discovery settles, tables are solved
        latencies, stamps, lost = client.measure(args.seconds, args.rate, with_scene)
    finally:
        client.close()
        try:
            process.communicate(timeout=args.seconds + 30)
        except subprocess.TimeoutExpired:
            process.kill()
    jitter = [abs(b - a - PERIOD_S * 1e9) for a, b in zip(stamps, stamps[1:])]
    return {"name": name, "count": len(latencies), "lost": lost, "p50": percentile_ms(latencies, 50), "p99": percentile_ms(latencies, 99),
            "max": max(latencies, default=0) / 1e6, "jitter_p50": percentile_ms(jitter, 50), "jitter_p99": percentile_ms(jitter, 99),
            "jitter_max": max(jitter, default=math.nan) / 1e6, "decisions": len(stamps)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="measured seconds per variant (default 20)")
    parser.add_argument("--rate", type=float, default=50.0, help="cmd_vel rate in Hz (default 50; nav2 sends 20)")
    parser.add_argument("--domain-id", type=int, default=199)
    parser.add_argument("--relay", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    lifetime = args.seconds + 6.0
    if args.relay:
        return serve_relay(args.domain_id, lifetime)

    os.environ["CYCLONEDDS_URI"] = loopback_config()
    recording = Path(tempfile.mkdtemp()) / "bench.mcap"
    node = [sys.executable, "-m", "chicken_traffic.cli", "ros-bridge", "--quiet", "--domain-id", str(args.domain_id), "--duration", str(lifetime), "--seed", "0",
            "--set", "pedestrian_source=detections", "--set", "speed_source=commanded"]  # the client's vision_msgs scene, no odometry
    variants = [
        ("relay (baseline)", [sys.executable, __file__, "--relay", "--domain-id", str(args.domain_id), "--seconds", str(args.seconds)], False),
        ("node", node, True),
        ("node --record", [*node, "--record", str(recording)], True),
    ]
    results = []
    for name, command, with_scene in variants:
        print(f"measuring {name} for {args.seconds:g} s at {args.rate:g} Hz ...", file=sys.stderr)
        results.append(run_variant(name, command, args.domain_id, args, with_scene))
    baseline = results[0]
    print(f"\ncmd_vel -> modulated Twist on loopback, {args.rate:g} Hz, {args.seconds:g} s each (end to end: 2 DDS deliveries); "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(f"{'variant':<18} {'n':>6} {'lost':>5} {'p50 ms':>8} {'p99 ms':>8} {'max ms':>8} {'p99 vs relay':>13} {'p99 < 5 ms':>11}")
    for r in results:
        print(f"{r['name']:<18} {r['count']:>6} {r['lost']:>5} {r['p50']:>8.3f} {r['p99']:>8.3f} {r['max']:>8.2f} "
              f"{r['p99'] / baseline['p99']:>12.2f}x {'met' if r['p99'] < 5 else 'NOT met':>11}")
    inside = in_node_latencies(recording)
    print(f"\nin node (take to publish, from the recording): p50 {percentile_ms(inside, 50):.3f} ms, p99 {percentile_ms(inside, 99):.3f} ms, n {len(inside)}")
    print(f"\ndecision period {PERIOD_S} s, jitter |interval - period|:")
    for r in results[1:]:
        print(f"{r['name']:<18} decisions {r['decisions']:>4}  p50 {r['jitter_p50']:.3f} ms  p99 {r['jitter_p99']:.3f} ms  max {r['jitter_max']:.3f} ms")
    print("\ndecide() in process (the game and the safety envelope):")
    for pedestrians in (1, 10):
        times = decision_times(pedestrians)
        print(f"{pedestrians:>2} pedestrian(s)     p50 {percentile_ms(times, 50):.3f} ms  p99 {percentile_ms(times, 99):.3f} ms  n {len(times)}")


if __name__ == "__main__":
    main()
