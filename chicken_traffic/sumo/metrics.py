"""What a run records: per-decision rows, per-interaction rows, per-agent delays and the summary.

Rows are streamed to CSV as they happen, so an interrupted run keeps everything up to the last
finished decision step. An *interaction* is one vehicle and one pedestrian heading for the same
conflict point (a vehicle lane over a crossing) within the lookahead, from the first step both are
before it until both have cleared it.
"""

from __future__ import annotations

import csv
import gzip
import json
import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

DECISION_COLUMNS = [
    "time_s", "interaction_id", "vehicle_id", "pedestrian_id", "crossing_id", "vehicle_policy", "pedestrian_policy",
    "vehicle_distance_m", "pedestrian_distance_m", "vehicle_boxes", "pedestrian_boxes", "game_boxes", "interesting",
    "reason", "vehicle_yield_prob", "pedestrian_yield_prob", "vehicle_action", "pedestrian_action",
    "vehicle_speed_mps", "vehicle_command_mps", "pedestrian_speed_mps", "pedestrian_command_mps", "envelope_state",
    "vehicle_u_crash", "pedestrian_u_crash",
]
INTERACTION_COLUMNS = [
    "interaction_id", "vehicle_id", "pedestrian_id", "crossing_id", "start_time_s", "end_time_s", "vehicle_controlled",
    "decisions", "games_played", "vehicle_boxes", "pedestrian_boxes", "vehicle_yield_prob", "pedestrian_yield_prob",
    "vehicle_action", "pedestrian_action", "vehicle_slow_steps", "pedestrian_slow_steps", "vehicle_min_speed_mps",
    "pedestrian_min_speed_mps", "passed_first",
    "min_separation_m", "near_miss", "collision_sumo", "collision_geometric", "collision",
    "envelope_brake", "emergency_stop", "pedestrian_broke_assumption", "collision_vehicle_at_fault",
    "vehicle_u_crash", "pedestrian_u_crash",
]
AGENT_COLUMNS = ["agent_id", "kind", "completed", "depart_s", "duration_s", "delay_s"]


def open_text(path: Path, mode: str = "r"):
    """A text file, gzip-compressed when its name ends in ``.gz`` (SUMO reads and writes those too)."""
    return gzip.open(path, mode + "t", newline="") if path.suffix == ".gz" else path.open(mode, newline="")


def output_name(name: str, compressed: bool) -> str:
    """A run's output file name: ``name``, or ``name.gz`` for compressed outputs (studies of many runs)."""
    return name + ".gz" if compressed else name


def separation(pedestrian_xy: np.ndarray, front_xy: np.ndarray, angle_deg: np.ndarray, length: np.ndarray | float, width: float,
               pedestrian_radius: float) -> np.ndarray:
    """Gap (m) between a pedestrian's disc and a vehicle's rectangle; negative when they overlap.

    SUMO's vehicle position is the middle of its front bumper; its angle is in degrees clockwise
    from north, so the heading is ``(sin, cos)``.
    """
    heading = np.stack([np.sin(np.radians(angle_deg)), np.cos(np.radians(angle_deg))], axis=-1)
    offset = pedestrian_xy - front_xy
    along = np.sum(offset * heading, axis=-1)  # 0 at the front, -length at the back
    lateral = offset[..., 0] * heading[..., 1] - offset[..., 1] * heading[..., 0]
    outside_along = np.maximum(along, 0.0) + np.maximum(-length - along, 0.0)
    outside_lateral = np.maximum(np.abs(lateral) - width / 2, 0.0)
    return np.hypot(outside_along, outside_lateral) - pedestrian_radius


def near_miss(vehicle_distance: np.ndarray, pedestrian_distance: np.ndarray, vehicle_speed: np.ndarray,
              pedestrian_speed: np.ndarray, period: float, length: float, width: float, pedestrian_radius: float) -> np.ndarray:
    """Both inside their crash boxes at once.

    An agent's crash box is where its body overlaps the other's path (the vehicle: from its front
    reaching the pedestrian's line until its back has left it; the pedestrian: within the
    vehicle's half width of the lane centre line) extended by what it covers in one decision
    period at its current speed: one held decision from touching. A vehicle standing at the
    crossing is in no crash box; distances are signed, negative past the conflict point.
    """
    vehicle_in = (vehicle_distance > -(length + pedestrian_radius)) & (vehicle_distance < pedestrian_radius + vehicle_speed * period)
    pedestrian_in = np.abs(pedestrian_distance) < width / 2 + pedestrian_radius + pedestrian_speed * period
    return vehicle_in & pedestrian_in


@dataclass
class Interaction:
    """The running record of one interaction."""

    interaction_id: int
    vehicle_id: str
    pedestrian_id: str
    crossing_id: str
    start_time_s: float
    vehicle_controlled: bool
    end_time_s: float = math.nan
    decisions: int = 0
    games_played: int = 0
    first: dict[str, Any] = field(default_factory=dict)
    vehicle_slow_steps: int = 0
    pedestrian_slow_steps: int = 0
    vehicle_min_speed_mps: float = math.inf
    pedestrian_min_speed_mps: float = math.inf
    passed_first: str = "none"
    min_separation_m: float = math.inf
    near_miss: bool = False
    collision_sumo: bool = False
    collision_geometric: bool = False
    envelope_brake: bool = False
    """The safety envelope braked this vehicle for this pedestrian at least once."""
    emergency_stop: bool = False
    """... at its maximum deceleration: the game's crash cell reached without contact."""
    pedestrian_broke_assumption: bool = False
    """The person did what the envelope assumes it does not (chicken_traffic.safety): moved faster
    than FAST toward the band, stopped in it, came back into it, walked into a vehicle standing
    still, or was inserted by SUMO (departed) where the vehicle could no longer stop for it."""
    vehicle_could_stop_then: bool = False
    """When it first did, the vehicle could still stop before the zone."""
    last_across: float = math.nan
    last_walk: float = math.nan
    vehicle_u_crash: float = math.nan
    """The vehicle's and the pedestrian's own crash penalties (s) in this interaction."""
    pedestrian_u_crash: float = math.nan

    @property
    def collision(self) -> bool:
        return self.collision_sumo or self.collision_geometric

    def appeared(self, vehicle_can_stop: bool) -> None:
        """The person was just inserted by SUMO (departed) in this pair: where the vehicle could no
        longer stop for it, whatever follows is not the vehicle's doing (no sensor sees a person
        before it exists); where it could, the vehicle still answers for it."""
        if not vehicle_can_stop:
            self.pedestrian_broke_assumption, self.vehicle_could_stop_then = True, False

    @property
    def vehicle_at_fault(self) -> bool:
        """A contact the vehicle could have avoided: the person kept to the assumption, or broke it
        while the vehicle could still stop."""
        return self.collision and (not self.pedestrian_broke_assumption or self.vehicle_could_stop_then)

    def row(self) -> dict[str, Any]:
        first = self.first
        return {
            "interaction_id": self.interaction_id, "vehicle_id": self.vehicle_id, "pedestrian_id": self.pedestrian_id,
            "crossing_id": self.crossing_id, "start_time_s": self.start_time_s, "end_time_s": self.end_time_s,
            "vehicle_controlled": int(self.vehicle_controlled), "decisions": self.decisions, "games_played": self.games_played,
            "vehicle_boxes": first.get("vehicle_boxes", ""), "pedestrian_boxes": first.get("pedestrian_boxes", ""),
            "vehicle_yield_prob": first.get("vehicle_yield_prob", ""), "pedestrian_yield_prob": first.get("pedestrian_yield_prob", ""),
            "vehicle_action": first.get("vehicle_action", ""), "pedestrian_action": first.get("pedestrian_action", ""),
            "vehicle_slow_steps": self.vehicle_slow_steps, "pedestrian_slow_steps": self.pedestrian_slow_steps,
            "vehicle_min_speed_mps": round(self.vehicle_min_speed_mps, 4),
            "pedestrian_min_speed_mps": round(self.pedestrian_min_speed_mps, 4),
            "passed_first": self.passed_first, "min_separation_m": round(self.min_separation_m, 3),
            "near_miss": int(self.near_miss), "collision_sumo": int(self.collision_sumo),
            "collision_geometric": int(self.collision_geometric),
            "collision": int(self.collision),
            "envelope_brake": int(self.envelope_brake), "emergency_stop": int(self.emergency_stop),
            "pedestrian_broke_assumption": int(self.pedestrian_broke_assumption),
            "collision_vehicle_at_fault": int(self.vehicle_at_fault),
            "vehicle_u_crash": round(self.vehicle_u_crash, 4), "pedestrian_u_crash": round(self.pedestrian_u_crash, 4),
        }


class Recorder:
    """Streams decisions and interactions to ``out_dir`` and keeps the counts for the summary."""

    def __init__(self, out_dir: Path, decisions: bool = True, compressed: bool = False) -> None:
        out_dir.mkdir(parents=True, exist_ok=True)
        self.out_dir = out_dir
        decisions_path = out_dir / output_name("decisions.csv", compressed)
        for earlier in ("decisions.csv", "decisions.csv.gz"):  # never leave an earlier run's rows beside this run's
            (out_dir / earlier).unlink(missing_ok=True)
        self._decisions_file = open_text(decisions_path, "w") if decisions else None
        self._interactions_file = open_text(out_dir / output_name("interactions.csv", compressed), "w")
        self.decisions = csv.writer(self._decisions_file) if decisions else None
        """Rows in DECISION_COLUMNS order; None when per-step decisions are not recorded."""
        self.interactions = csv.DictWriter(self._interactions_file, INTERACTION_COLUMNS)
        if self.decisions is not None:
            self.decisions.writerow(DECISION_COLUMNS)
        self.interactions.writeheader()
        self.open: dict[tuple[str, str, str], Interaction] = {}
        self.finished = {"interactions": 0, "games_played": 0, "near_misses": 0, "collisions": 0,
                         "collisions_sumo": 0, "collisions_geometric": 0, "collisions_vehicle_at_fault": 0,
                         "collisions_pedestrian_caused": 0, "emergency_stops": 0, "envelope_brakes": 0}
        self.games_played = 0
        self._next_id = 0

    def interaction(self, key: tuple[str, str, str], time_s: float, vehicle_controlled: bool) -> Interaction:
        """The open interaction of ``key`` (vehicle, pedestrian, crossing), opened if new."""
        if key not in self.open:
            self.open[key] = Interaction(self._next_id, *key, start_time_s=time_s, vehicle_controlled=vehicle_controlled)
            self._next_id += 1
        return self.open[key]

    def close(self, key: tuple[str, str, str], time_s: float) -> None:
        """Finish an interaction: write its row and add it to the counts."""
        record = self.open.pop(key)
        record.end_time_s = time_s
        row = record.row()
        self.interactions.writerow(row)
        self.finished["interactions"] += 1
        self.finished["games_played"] += int(record.games_played > 0)
        self.finished["near_misses"] += row["near_miss"]
        self.finished["collisions"] += row["collision"]
        self.finished["collisions_sumo"] += row["collision_sumo"]
        self.finished["collisions_geometric"] += row["collision_geometric"]
        self.finished["collisions_vehicle_at_fault"] += row["collision_vehicle_at_fault"]
        self.finished["collisions_pedestrian_caused"] += row["collision"] - row["collision_vehicle_at_fault"]
        self.finished["emergency_stops"] += row["emergency_stop"]
        self.finished["envelope_brakes"] += row["envelope_brake"]

    def close_all(self, time_s: float) -> None:
        for key in list(self.open):
            self.close(key, time_s)
        for handle in (self._decisions_file, self._interactions_file):
            if handle:
                handle.flush()

    def shutdown(self) -> None:
        for handle in (self._decisions_file, self._interactions_file):
            if handle:
                handle.close()


def agent_delays(tripinfo: Path, agents_csv: Path) -> dict[str, Any]:
    """Per-agent delay from SUMO's tripinfo (``timeLoss`` + ``departDelay``: time lost against
    free flow, waiting to enter included), written to ``agents_csv``; returns the summary figures.

    Unfinished trips (written by ``--tripinfo-output.write-unfinished``) count with the delay they
    had so far: a frozen vehicle's delay is not hidden by its never arriving.
    """
    rows = []
    if tripinfo.exists():
        try:
            with open_text(tripinfo) as handle:
                root = ET.parse(handle).getroot()
        except (ET.ParseError, EOFError, gzip.BadGzipFile):  # cut short by an interrupted run: what was written counts
            root = ET.Element("tripinfos")
        for trip in root.iter("tripinfo"):
            rows.append({"agent_id": trip.get("id"), "kind": "vehicle", "completed": int(float(trip.get("arrival", "-1")) >= 0),
                         "depart_s": float(trip.get("depart")), "duration_s": float(trip.get("duration")),
                         "delay_s": float(trip.get("timeLoss")) + max(float(trip.get("departDelay", "0")), 0.0)})
        for person in root.iter("personinfo"):
            walks = person.findall("walk")
            completed = bool(walks) and all(float(w.get("arrival", "-1")) >= 0 for w in walks)
            rows.append({"agent_id": person.get("id"), "kind": "pedestrian", "completed": int(completed),
                         "depart_s": float(person.get("depart")),
                         "duration_s": sum(float(w.get("duration", "0")) for w in walks),
                         "delay_s": sum(float(w.get("timeLoss", "0")) for w in walks) + max(float(person.get("departDelay", "0") or 0), 0.0)})
    with open_text(agents_csv, "w") as handle:
        writer = csv.DictWriter(handle, AGENT_COLUMNS)
        writer.writeheader()
        writer.writerows(rows)

    def mean_delay(kind: str) -> float | None:
        delays = [r["delay_s"] for r in rows if r["kind"] == kind]
        return round(float(np.mean(delays)), 3) if delays else None

    return {
        "vehicles_completed": sum(r["completed"] for r in rows if r["kind"] == "vehicle"),
        "pedestrians_completed": sum(r["completed"] for r in rows if r["kind"] == "pedestrian"),
        "vehicle_mean_delay_s": mean_delay("vehicle"),
        "pedestrian_mean_delay_s": mean_delay("pedestrian"),
    }


def write_summary(path: Path, summary: dict[str, Any]) -> None:
    """Write ``summary.json`` atomically: a reader (a resumed sweep) sees the old file or the whole new one."""
    partial = path.with_name(path.name + ".partial")
    partial.write_text(json.dumps(summary, indent=2) + "\n")
    os.replace(partial, path)
