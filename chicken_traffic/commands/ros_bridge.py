"""``chicken-traffic ros-bridge``: run the ChickenSpeedModulator node between nav2 and the motor driver."""

from __future__ import annotations

import argparse
import logging
import signal
import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from vehicle_io.node import ChickenSpeedModulator

BACKENDS = ("auto", "cyclonedds", "rclpy")


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "ros-bridge",
        help="run the ChickenSpeedModulator ROS 2 node (Cyclone DDS, no ROS install needed)",
        description="Subscribes to nav2's /cmd_vel, /plan, /localization_pose, pedestrian detections (by default the pod's "
        "yolov8_msgs on /yolo/detections_3d and /yolo/detections_speed) and the pod's odometry (/rtabmap_odom); publishes "
        "/cmd_vel_chicken_modulated (under the safety envelope's cap unless safety=none), /chicken_game_info, a conflict "
        "marker, a JSON status and the envelope's, the inputs' and the topics' state on /diagnostics; a publisher of another "
        "type on a subscribed topic is logged as an error. "
        "Example: chicken-traffic ros-bridge --config vehicle_io/pod.yaml --record run.mcap",
    )
    parser.add_argument("--config", type=Path, metavar="YAML", help="settings file (see vehicle_io/pod.yaml); default: the pod's defaults")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="override one setting, nested keys with dots: topics.cmd_vel=/cmd_vel_nav, controller.u_crash=3")
    parser.add_argument("--u-crash", type=float, metavar="SECONDS", help="the vehicle's crash penalty (controller.u_crash)")
    parser.add_argument("--seed", type=int, help="seed of the action draws (controller.seed; default: random, recorded)")
    parser.add_argument("--record", type=Path, metavar="RUN.mcap", help="record every input and output to this MCAP file")
    parser.add_argument("--duration", type=float, metavar="SECONDS", help="stop after this long (default: run until Ctrl-C)")
    parser.add_argument("--domain-id", type=int, metavar="N", help="DDS domain (default: ROS_DOMAIN_ID, else 0)")
    parser.add_argument("--backend", choices=BACKENDS, default="auto", help="auto: rclpy when importable, else cyclonedds")
    parser.add_argument("--quiet", action="store_true", help="log errors only")
    parser.set_defaults(func=run)


def _transport(backend: str, domain_id: int | None):
    """The chosen transport; ``auto`` prefers rclpy (a sourced ROS 2) and falls back to Cyclone DDS."""
    if backend in ("auto", "rclpy"):
        try:
            from vehicle_io.transport_rclpy import RclpyTransport

            return RclpyTransport(domain_id)
        except ImportError:
            if backend == "rclpy":
                from chicken_traffic.errors import ChickenInputError

                raise ChickenInputError("--backend rclpy needs a sourced ROS 2 (rclpy is not importable); use --backend cyclonedds") from None
    from vehicle_io.transport_cyclone import CycloneTransport

    return CycloneTransport(domain_id)


def _serve(node: ChickenSpeedModulator, duration: float | None) -> bool:
    """Run ``node`` until ``duration`` or Ctrl-C / SIGTERM, then close its recording; True when interrupted.

    A signal stops the node between two callbacks, so the recording is closed cleanly; a second
    Ctrl-C interrupts at once. With a ``duration``, an interrupted recording is marked incomplete.
    """
    stopped_by: list[int] = []

    def on_signal(signum: int, _frame: object) -> None:
        stopped_by.append(signum)
        signal.signal(signal.SIGINT, signal.default_int_handler)
        node.stop()

    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, on_signal)
    interrupted = False
    try:
        node.run(duration)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        interrupted = interrupted or bool(stopped_by)
        if node.recorder is not None:
            node.recorder.close(complete=not (interrupted and duration is not None), reason="interrupted" if interrupted else "ended")
    return interrupted


def run(args: argparse.Namespace) -> int:
    from chicken_traffic.errors import ChickenInputError
    from vehicle_io.config import load_config
    from vehicle_io.node import ChickenSpeedModulator
    from vehicle_io.recording import McapRecorder
    from vehicle_io.transport_cyclone import ros_domain_id

    if args.duration is not None and not args.duration > 0:
        raise ChickenInputError(f"--duration must be > 0 seconds, got {args.duration}")
    overrides = list(args.set)
    overrides += [f"controller.u_crash={args.u_crash}"] if args.u_crash is not None else []
    overrides += [f"controller.seed={args.seed}"] if args.seed is not None else []
    config = load_config(args.config, overrides)
    logging.basicConfig(level=logging.ERROR if args.quiet else logging.INFO, stream=sys.stderr, format="ros-bridge: %(levelname)s %(message)s")

    transport = _transport(args.backend, None if args.domain_id is None else ros_domain_id(args.domain_id))
    try:  # close the transport whatever happens: cyclonedds may hang at exit otherwise
        node = ChickenSpeedModulator(transport, config)
        if args.record is not None:
            node.recorder = McapRecorder(args.record, node.config)
        logging.getLogger("vehicle_io").info(
            "%s on domain %s, %s -> %s, seed %d%s", transport.name, getattr(transport, "domain_id", "ROS_DOMAIN_ID"),
            config["topics"]["cmd_vel"], config["topics"]["cmd_vel_out"], node.core.seed,
            f", recording to {args.record}" if args.record else "")
        interrupted = _serve(node, args.duration)
    finally:
        transport.close()
    core = node.core
    print(f"ros-bridge: stopped{' (interrupted)' if interrupted else ''}; decision errors {core.errors}, "
          f"handler errors {node.errors}, dropped {dict(core.dropped) or 0}", file=sys.stderr)
    return 0
