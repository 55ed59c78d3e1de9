"""Settings of the ChickenSpeedModulator: ``default_config()``, a YAML file, and ``KEY=VALUE`` overrides.

Nested keys are written with dots on the command line (``topics.cmd_vel=/cmd_vel_nav``,
``controller.u_crash=3``). The ``controller`` section is passed to
:class:`chicken_traffic.ChickenController` as it is and checked there.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from chicken_traffic.cli import parse_setting
from chicken_traffic.controller import ChickenController
from chicken_traffic.errors import ChickenInputError


def default_config() -> dict[str, Any]:
    """Every setting and its default: the pod's topics, frames and numbers (MODEL.md)."""
    return {
        "topics": {
            "pose": "/localization_pose",
            "plan": "/plan",
            "cmd_vel": "/cmd_vel",
            "detections": "/yolo/detections_3d",
            "people": "/people",
            "cmd_vel_out": "/cmd_vel_chicken_modulated",
            "game_info": "/chicken_game_info",
            "marker": "/chicken_conflict_marker",
            "status": "/chicken_game_status",
        },
        "pedestrian_source": "detections",  # or "people": people_msgs/People, which carries velocities
        "map_frame": "map",
        "update_period": 0.5,  # s between decisions; a decision holds until the next
        "pedestrian_timeout": 1.0,  # s; an older track is ignored
        "pose_timeout": 1.0,  # s; an older pose means no pose
        "plan_timeout": None,  # s or None: nav2 publishes a plan only when it replans
        "velocity_smoothing": 0.5,  # weight of the newest velocity estimate (1 = no smoothing)
        "track_gate": 1.0,  # m; a detection without an id continues the nearest anonymous track this close
        "pedestrian_classes": [],  # hypothesis class_ids that are pedestrians; empty: every detection
        "controller": {
            "u_crash": 100.0,
            "vehicle_fast_speed": 0.2,
            "pedestrian_fast_speed": 0.4,
            "vehicle_box": 0.08,
            "pedestrian_box": 0.2,
            "seed": None,
        },
    }


PEDESTRIAN_SOURCES = ("detections", "people")
"""detections: vision_msgs/Detection3DArray, velocities estimated per track; people: people_msgs/People with velocities."""

_POSITIVE = ("update_period", "pedestrian_timeout", "pose_timeout", "track_gate")


def validate(config: dict[str, Any]) -> dict[str, Any]:
    """``config`` checked against :func:`default_config`'s keys and ranges; raises ChickenInputError."""
    _check_keys(config, default_config(), "")
    for name in _POSITIVE:
        _require_positive(name, config[name])
    if config["plan_timeout"] is not None:
        _require_positive("plan_timeout", config["plan_timeout"])
    smoothing = config["velocity_smoothing"]
    if isinstance(smoothing, bool) or not isinstance(smoothing, (int, float)) or not 0 < smoothing <= 1:
        raise ChickenInputError(f"velocity_smoothing must be in (0, 1], got {smoothing!r}")
    for key, topic in config["topics"].items():
        if not (isinstance(topic, str) and topic.startswith("/") and len(topic) > 1):
            raise ChickenInputError(f"topics.{key} must be an absolute ROS topic name such as /cmd_vel, got {topic!r}")
    if not (isinstance(config["map_frame"], str) and config["map_frame"]):
        raise ChickenInputError(f"map_frame must be a non-empty frame id, got {config['map_frame']!r}")
    if config["pedestrian_source"] not in PEDESTRIAN_SOURCES:
        raise ChickenInputError(f"pedestrian_source must be one of {', '.join(PEDESTRIAN_SOURCES)}, got {config['pedestrian_source']!r}")
    classes = config["pedestrian_classes"]
    if not (isinstance(classes, list) and all(isinstance(c, str) for c in classes)):
        raise ChickenInputError(f"pedestrian_classes must be a list of class ids, got {classes!r}")
    if not isinstance(config["controller"], dict):
        raise ChickenInputError("controller must be a mapping of ChickenController settings")
    ChickenController(**config["controller"])  # raises ChickenInputError naming a bad setting
    return config


def _check_keys(config: Any, defaults: dict[str, Any], prefix: str) -> None:
    if not isinstance(config, dict):
        raise ChickenInputError(f"{prefix.rstrip('.') or 'the configuration'} must be a mapping, got {config!r}")
    unknown = sorted(set(config) - set(defaults))
    if unknown and prefix != "controller.":  # the controller checks its own keys
        raise ChickenInputError(f"unknown setting(s) {', '.join(prefix + k for k in unknown)}; allowed: {', '.join(prefix + k for k in defaults)}")
    for key, default in defaults.items():
        if isinstance(default, dict) and key in config:
            _check_keys(config[key], default, f"{prefix}{key}.")


def _require_positive(name: str, value: Any) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
        raise ChickenInputError(f"{name} must be a number > 0 (seconds or metres), got {value!r}")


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
