"""Settings of the ChickenSpeedModulator: ``default_config()``, a YAML file, and ``KEY=VALUE`` overrides.

Nested keys are written with dots on the command line (``topics.cmd_vel=/cmd_vel_nav``,
``controller.u_crash=3``). The ``controller`` section is passed to
:class:`chicken_traffic.ChickenController` as it is and checked there.
"""

from __future__ import annotations

import copy
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from chicken_traffic.controller import ChickenController
from chicken_traffic.errors import ChickenInputError
from chicken_traffic.safety import ASSUMPTIONS
from chicken_traffic.settings import checked_choice, checked_keys, checked_number, parse_setting

KIND = "ROS"
LIMIT = 1e300
"""Upper end of the node's seconds, metres and m/s^2: any finite number."""


def default_config() -> dict[str, Any]:
    """Every setting and its default: the pod's topics, frames and numbers (docs/model.md)."""
    return {
        "topics": {
            "pose": "/localization_pose",
            "plan": "/plan",
            "cmd_vel": "/cmd_vel",
            "detections": "/yolo/detections_3d",
            "detections_speed": "/yolo/detections_speed",
            "people": "/people",
            "odom": "/rtabmap_odom",
            "cmd_vel_out": "/cmd_vel_chicken_modulated",
            "game_info": "/chicken_game_info",
            "marker": "/chicken_conflict_marker",
            "status": "/chicken_game_status",
            "diagnostics": "/diagnostics",
        },
        "pedestrian_source": "yolov8",  # the pod's yolov8_msgs/DetectionArray; or "detections" (vision_msgs) or "people" (people_msgs)
        "pedestrian_class_names": ["person"],  # yolov8 class_name values that are pedestrians; empty: every detection
        "speed_slop": 0.5,  # s; a /yolo/detections_speed velocity pairs with a detection of its id stamped this close (the pod's synchroniser's slop), else the velocity is estimated
        "speed_source": "odometry",  # the envelope's pod speed: /rtabmap_odom's measured speed; or "commanded": the node's last output
        "odom_timeout": 0.5,  # s; older odometry (or none, or rtabmap's lost-odometry message) stops the pod
        "map_frame": "map",
        "update_period": 0.5,  # s between decisions; a decision holds until the next
        "pedestrian_timeout": 1.0,  # s; an older track: no game (FAST)
        "perception_timeout": 1.0,  # s; no pedestrian message (an empty one counts) this long: the node stops the pod; the envelope treats a track unseen this long as still possible, grown by FAST x age
        "pose_timeout": 1.0,  # s; an older pose means no pose: the node stops the pod
        "plan_timeout": 5.0,  # s; an older plan: the node stops the pod (nav2's default tree replans at 1 Hz)
        "cmd_vel_timeout": 0.5,  # s without nav2's cmd_vel: the node publishes the zero Twist once, then nothing (twist_mux's timeout)
        "stamp_tolerance": {  # s a header stamp may differ from the node's clock; beyond: dropped and counted
            "future": 0.2,  # clocks of different machines disagree a little (chrony keeps them within ms)
            "past": 1.0,  # the detector's and localisation's latency; an older measurement is stale already
        },
        "discovery_timeout": 5.0,  # s after start-up; a subscribed topic still without a publisher of its type then: one ERROR, in the status and /diagnostics
        "watchdog_timeout": 1.5,  # s without a decision tick: the watchdog publishes a stop and an ERROR diagnostic
        "velocity_smoothing": 0.5,  # weight of the newest velocity estimate (1 = no smoothing)
        "track_gate": 1.0,  # m; a detection without an id continues the nearest anonymous track this close
        "pedestrian_classes": [],  # vision_msgs hypothesis class_ids that are pedestrians (pedestrian_source: detections); empty: every detection
        "safety": "envelope",  # or "none": the game's command alone (the paper's pure model)
        "envelope": {  # chicken_traffic.safety on the pod (vehicle_io.envelope); placeholders until measured on the pod
            "comfort_decel": 0.5,  # m/s^2, the pod's ordinary braking: the envelope's first choice
            "max_decel": 1.0,  # m/s^2, the most its brakes give: an emergency stop
            "stop_margin": 0.3,  # m; a braking pod aims to stand this far before the conflict zone
            "band_margin": 0.3,  # m; widens the band the pod sweeps across a pedestrian's path
            "reaction": None,  # s from a decision to the wheels; None: update_period
            "assumption": "walking",  # or "worst-case" (RSS-like); see chicken_traffic.safety
        },
        "vehicle": {"length": 1.5, "width": 0.9, "front": 0.75},  # m; front: from the pose to the front bumper
        "pedestrian_radius": 0.25,  # m
        "controller": {
            "u_crash": 100.0,
            "vehicle_fast_speed": 0.2,
            "pedestrian_fast_speed": 0.4,
            "vehicle_box": 0.08,
            "pedestrian_box": 0.2,
            "seed": None,
        },
    }


PEDESTRIAN_SOURCES = ("yolov8", "detections", "people")
"""yolov8: the pod's yolov8_msgs/DetectionArray, velocities from /yolo/detections_speed (else estimated); detections:
vision_msgs/Detection3DArray, velocities estimated per track; people: people_msgs/People with velocities."""

SPEED_SOURCES = ("odometry", "commanded")
"""odometry: the pod's measured speed from nav_msgs/Odometry (stale or missing: a stop); commanded: the node's last output."""

SAFETY_MODES = ("envelope", "none")
"""envelope: the safety envelope caps every command (vehicle_io.envelope); none: the game alone."""

_POSITIVE = ("update_period", "pedestrian_timeout", "perception_timeout", "pose_timeout", "plan_timeout", "cmd_vel_timeout",
             "watchdog_timeout", "odom_timeout", "speed_slop", "discovery_timeout", "track_gate", "pedestrian_radius", "envelope.comfort_decel", "envelope.max_decel", "vehicle.length",
             "vehicle.width")
_NON_NEGATIVE = ("envelope.stop_margin", "envelope.band_margin", "vehicle.front", "stamp_tolerance.future", "stamp_tolerance.past")


def validate(config: dict[str, Any]) -> dict[str, Any]:
    """``config`` checked against :func:`default_config`'s keys and ranges; raises ChickenInputError."""
    checked_keys(config, default_config(), KIND, open_sections=("controller",))  # the controller checks its own keys
    for name in _POSITIVE:
        checked_number(name, _setting(config, name), 0.0, LIMIT, kind=KIND)
    for name in _NON_NEGATIVE:
        checked_number(name, _setting(config, name), 0.0, LIMIT, low_inclusive=True, kind=KIND)
    if config["watchdog_timeout"] <= config["update_period"]:
        raise ChickenInputError(f"watchdog_timeout ({config['watchdog_timeout']}) must be longer than update_period ({config['update_period']}): "
                                "the watchdog would bark between two healthy ticks")
    _validate_envelope(config)
    checked_number("velocity_smoothing", config["velocity_smoothing"], 0.0, 1.0, kind=KIND)
    for key, topic in config["topics"].items():
        if not (isinstance(topic, str) and topic.startswith("/") and len(topic) > 1):
            raise ChickenInputError(f"topics.{key} must be an absolute ROS topic name such as /cmd_vel, got {topic!r}")
    if not (isinstance(config["map_frame"], str) and config["map_frame"]):
        raise ChickenInputError(f"map_frame must be a non-empty frame id, got {config['map_frame']!r}")
    checked_choice("pedestrian_source", config["pedestrian_source"], PEDESTRIAN_SOURCES, kind=KIND)
    checked_choice("speed_source", config["speed_source"], SPEED_SOURCES, kind=KIND)
    for key in ("pedestrian_classes", "pedestrian_class_names"):
        classes = config[key]
        if not (isinstance(classes, list) and all(isinstance(c, str) for c in classes)):
            raise ChickenInputError(f"{key} must be a list of class names (strings), got {classes!r}")
    ChickenController(**config["controller"])  # raises ChickenInputError naming a bad setting
    return config


def _setting(config: dict[str, Any], dotted: str) -> Any:
    """The value of a dotted key such as ``envelope.max_decel``."""
    for part in dotted.split("."):
        config = config[part]
    return config


def _validate_envelope(config: dict[str, Any]) -> None:
    """The envelope's choices and the relations between its numbers."""
    checked_choice("safety", config["safety"], SAFETY_MODES, kind=KIND)
    envelope, vehicle = config["envelope"], config["vehicle"]
    checked_choice("envelope.assumption", envelope["assumption"], ASSUMPTIONS, kind=KIND)
    checked_number("envelope.reaction", envelope["reaction"], 0.0, LIMIT, low_inclusive=True, kind=KIND, optional=True)
    if envelope["max_decel"] < envelope["comfort_decel"]:
        raise ChickenInputError(f"envelope.max_decel ({envelope['max_decel']}) must be at least envelope.comfort_decel ({envelope['comfort_decel']})")
    if vehicle["front"] > vehicle["length"]:
        raise ChickenInputError(f"vehicle.front ({vehicle['front']}) must be within vehicle.length ({vehicle['length']}): the pose is on the pod")


def merge(base: dict[str, Any], update: dict[str, Any]) -> dict[str, Any]:
    """``base`` with ``update`` laid over it, nested mappings merged key by key."""
    merged = copy.deepcopy(base)
    for key, value in update.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = merge(merged[key], value)
        else:
            merged[key] = copy.deepcopy(value)
    return merged


def parse_override(text: str) -> dict[str, Any]:
    """``"a.b=VALUE"`` as ``{"a": {"b": VALUE}}``; VALUE is read as JSON, else kept as a string."""
    key, value = parse_setting(text)
    for part in reversed(key.split(".")):
        value = {part: value}
    return value


def load_config(path: str | Path | None = None, overrides: Iterable[str] = ()) -> dict[str, Any]:
    """Defaults, then the YAML file at ``path`` (if any), then ``KEY=VALUE`` overrides; validated."""
    config = default_config()
    if path is not None:
        import yaml

        try:
            loaded = yaml.safe_load(Path(path).read_text()) or {}
        except yaml.YAMLError as exc:
            raise ChickenInputError(f"{path} is not valid YAML: {str(exc).splitlines()[0]}") from None
        if not isinstance(loaded, dict):
            raise ChickenInputError(f"{path} must hold a mapping of settings, got {type(loaded).__name__}")
        config = merge(config, loaded)
    for text in overrides:
        config = merge(config, parse_override(text))
    return validate(config)
