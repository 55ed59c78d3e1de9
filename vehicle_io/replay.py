"""Replay: re-run the decision module over a recording's inputs and compare with its recorded decisions.

The recorded inputs (pose, plan, the pedestrians' topics, odometry, cmd_vel: those
:meth:`vehicle_io.core.ModulatorCore.inputs` names for the recorded settings) are fed to a fresh
:class:`vehicle_io.core.ModulatorCore` with the recorded settings, in the order the node took
them and with the node's clock as it was; each recorded status message (one per decision) makes
the replay decide at the same instant. With the recorded seed every decision and every modulated
command (those a brake or a stop publishes at a decision included) is identical; with another seed
the geometry, boxes and probabilities still agree and only the drawn actions differ. A recording
made before the safety envelope existed (its settings have no ``safety``) replays with
``safety: none``, the fields it never recorded left out of the comparison, one from when a plan
never expired (``plan_timeout: null``) with an infinite one, and one from before the pod's sources
(issue 14: no ``speed_source``) with vision_msgs detections and the commanded speed, as it ran. What the node's watchdog published while
its decision tick stalled is not replayed (the replay has no tick to stall): those commands differ.
"""

from __future__ import annotations

import json
import logging
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from chicken_traffic.errors import ChickenInputError
from vehicle_io.config import default_config, merge
from vehicle_io.core import ModulatorCore
from vehicle_io.recording import CONFIG_METADATA, Recording, message_count, read_recording

DRAWN = ("action", "speed_multiplier")
"""Decision fields that depend on the random draw."""


@dataclass
class ReplayReport:
    """How the replayed decisions compare with the recorded ones."""

    path: str
    seed: int
    recorded_seed: int
    decisions: int = 0
    identical: int = 0
    """Decisions equal in every field."""
    same_action: int = 0
    same_game: int = 0
    """Decisions equal in every field but the drawn action and its multiplier."""
    commands: int = 0
    identical_commands: int = 0
    mismatches: list[dict[str, Any]] = field(default_factory=list)
    """The first few decisions that differ: field -> (recorded, replayed)."""
    complete: bool = False
    truncated: bool = False
    lost: str | None = None
    """What of the file could not be read (cut short, damaged chunks), in a sentence; None: nothing."""
    rows: list[dict[str, Any]] = field(default_factory=list, repr=False)
    """Per decision: time, recorded and replayed action, yield probability and reason."""

    @property
    def agreement(self) -> float:
        """Share of decisions identical in every field (1.0 with the recorded seed)."""
        return self.identical / self.decisions if self.decisions else 1.0

    def to_dict(self) -> dict[str, Any]:
        report = asdict(self)
        report.pop("rows")
        report["agreement"] = self.agreement
        return report


MAX_MISMATCHES = 10


def _normalised(record: dict[str, Any]) -> dict[str, Any]:
    """A decision as it reads back from the status JSON (lists, not tuples)."""
    return json.loads(json.dumps(record))


def replay(path: str | Path, seed: int | None = None, progress: bool = False) -> ReplayReport:
    """Replay the recording at ``path`` (with ``seed`` instead of the recorded one, if given)."""
    open(path, "rb").close()  # a missing file is an OSError now, before any progress bar
    found = Recording()
    messages = read_recording(path, found)
    core: ModulatorCore | None = None
    report: ReplayReport | None = None
    keys: dict[str, str] = {}
    last_output: Any = None
    quiet = logging.getLogger("vehicle_io")
    level = quiet.level
    quiet.setLevel(logging.CRITICAL + 1)  # the recorded run has logged its drops and errors already; setLevel, not .level =:
    # only setLevel clears the loggers' isEnabledFor caches, so the level set back holds for later callers in this process
    if progress:
        from tqdm import tqdm

        messages = tqdm(messages, desc="replay", unit="msg", total=message_count(path))
    try:
        for message in messages:
            if core is None:
                if found.config is None:
                    raise ChickenInputError(f"{path} has no '{CONFIG_METADATA}' metadata: not a chicken-traffic ros-bridge recording")
                config = _settings(found.config)
                recorded_seed = config["controller"]["seed"]
                config["controller"]["seed"] = recorded_seed if seed is None else seed
                core = ModulatorCore(config)
                report = ReplayReport(str(path), core.seed, recorded_seed)
                keys = {topic: key for key, topic in config["topics"].items()}
                inputs = core.inputs()
            key = keys.get(message.topic)
            if key in inputs:
                inputs[key][1](message.decode(), message.log_time_ns)
            elif key == "cmd_vel_out":
                last_output = message.decode()
            elif key == "cmd_vel":
                replayed_command = core.on_cmd_vel(message.decode(), message.log_time_ns)
                if replayed_command is not None:
                    report.commands += 1
                    report.identical_commands += replayed_command == last_output
                last_output = None
            elif key == "status":
                _compare(report, json.loads(message.decode().data), core)
                if core.held is not None or last_output is not None:  # a decision's own command precedes its status
                    report.commands += 1
                    report.identical_commands += core.held == last_output
                last_output = None
    except (KeyError, TypeError, ValueError) as exc:
        raise ChickenInputError(f"{path} is not a readable chicken-traffic recording: {type(exc).__name__}: {exc}") from None
    finally:
        quiet.setLevel(level)
    if report is None:
        why = "not an MCAP file, or cut short before its first message" if found.truncated else "an MCAP file without messages"
        raise ChickenInputError(f"{path} holds no messages of a chicken-traffic ros-bridge run ({why})")
    # The end marker can precede the last chunk in the file, so a cut file may still hold it.
    report.complete, report.truncated, report.lost = found.complete and not found.truncated, found.truncated, found.lost
    return report


def _settings(recorded: dict[str, Any]) -> dict[str, Any]:
    """The recorded settings over the defaults; a recording from before the envelope ran without one, one from
    when a plan never expired (``plan_timeout: null``) with an infinite one, one from before the pod's sources
    with vision_msgs detections and the commanded speed."""
    before_envelope = {} if "safety" in recorded else {"safety": "none"}
    before_pod = {} if "speed_source" in recorded else {"pedestrian_source": "detections", "speed_source": "commanded"}
    config = merge(merge(merge(default_config(), before_envelope), before_pod), recorded)
    if config["plan_timeout"] is None:
        config["plan_timeout"] = math.inf
    return config


def _compare(report: ReplayReport, recorded: dict[str, Any], core: ModulatorCore) -> None:
    replayed = _normalised(core.decide(recorded["stamp_ns"]).to_dict())
    differing = {k: (recorded[k], v) for k, v in replayed.items() if k in recorded and recorded[k] != v}
    report.decisions += 1
    report.identical += not differing
    report.same_action += recorded["action"] == replayed["action"]
    report.same_game += not (set(differing) - set(DRAWN))
    if differing and len(report.mismatches) < MAX_MISMATCHES:
        report.mismatches.append({"stamp_ns": recorded["stamp_ns"], **differing})
    report.rows.append({
        "time_s": recorded["stamp_ns"] * 1e-9,
        "reason": recorded["reason"],
        "recorded_action": recorded["action"],
        "replayed_action": replayed["action"],
        "vehicle_yield_prob": recorded["vehicle_yield_prob"],
        "replayed_vehicle_yield_prob": replayed["vehicle_yield_prob"],
        "game_boxes": recorded["game_boxes"],
    })
