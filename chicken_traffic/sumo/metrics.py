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
from pathlib import Path
from typing import Any

import numpy as np

DECISION_COLUMNS = [
    "time_s", "interaction_id", "vehicle_id", "pedestrian_id", "crossing_id", "vehicle_policy", "pedestrian_policy",
    "vehicle_distance_m", "pedestrian_distance_m", "vehicle_boxes", "pedestrian_boxes", "game_boxes", "interesting",
    "reason", "vehicle_yield_prob", "pedestrian_yield_prob", "vehicle_action", "pedestrian_action",
    "vehicle_speed_mps", "vehicle_command_mps", "pedestrian_speed_mps", "pedestrian_command_mps", "envelope_state",
    "vehicle_u_crash", "pedestrian_u_crash", "vehicle_priority",
]
INTERACTION_COLUMNS = [
    "interaction_id", "vehicle_id", "pedestrian_id", "crossing_id", "start_time_s", "end_time_s", "vehicle_controlled",
    "decisions", "games_played", "vehicle_boxes", "pedestrian_boxes", "vehicle_yield_prob", "pedestrian_yield_prob",
    "vehicle_action", "pedestrian_action", "vehicle_slow_steps", "pedestrian_slow_steps", "vehicle_min_speed_mps",
    "pedestrian_min_speed_mps", "passed_first",
    "min_separation_m", "near_miss", "collision_sumo", "collision_geometric", "collision",
    "envelope_brake", "emergency_stop", "pedestrian_broke_assumption", "collision_vehicle_at_fault",
    "vehicle_u_crash", "pedestrian_u_crash", "pedestrian_took_right_of_way",
]
DECISION_BATCH_ROWS = 20_000
"""Decision rows kept before they are written (an interrupted run writes them too; a killed one loses them)."""
AGENT_COLUMNS = ["agent_id", "kind", "state", "completed", "depart_s", "duration_s", "delay_s", "waiting_s"]
"""``state``: one of :data:`AGENT_STATES`; ``depart_s`` empty for a vehicle that never entered;
``waiting_s`` a person's time stood still, empty for a vehicle."""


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


PASSED_FIRST = ("none", "vehicle", "pedestrian", "tie")
"""``passed_first`` of an interaction, by its code in :attr:`Recorder.columns`."""
FIRST_ACTIONS = ("", "FAST", "SLOW")
"""The first decision's ``vehicle_action`` / ``pedestrian_action``, by code (0: no decision yet)."""
_TABLE_COLUMNS = {
    # name: (dtype, value of a newly opened interaction)
    "interaction_id": (np.int64, -1), "start_time_s": (float, math.nan), "vehicle_controlled": (bool, False),
    "decisions": (np.int64, 0), "games_played": (np.int64, 0),
    "vehicle_boxes": (np.int64, -1), "pedestrian_boxes": (np.int64, -1),
    "vehicle_yield_prob": (float, math.nan), "pedestrian_yield_prob": (float, math.nan),
    "vehicle_action": (np.int8, 0), "pedestrian_action": (np.int8, 0),
    "vehicle_slow_steps": (np.int64, 0), "pedestrian_slow_steps": (np.int64, 0),
    "vehicle_min_speed_mps": (float, math.inf), "pedestrian_min_speed_mps": (float, math.inf),
    "passed_first": (np.int8, 0), "min_separation_m": (float, math.inf), "near_miss": (bool, False),
    "collision_sumo": (bool, False), "collision_geometric": (bool, False),
    "envelope_brake": (bool, False),  # the safety envelope braked this vehicle for this pedestrian at least once
    "emergency_stop": (bool, False),  # ... at its maximum deceleration: the game's crash cell reached without contact
    # the person did what the envelope assumes it does not (chicken_traffic.safety): moved faster than FAST
    # toward the band, stopped in it, came back into it, stepped onto a crossing where the vehicle had the
    # right of way, walked into a vehicle standing still, or was inserted by SUMO (departed) where the
    # vehicle could no longer stop for it
    "pedestrian_broke_assumption": (bool, False),
    "vehicle_could_stop_then": (bool, False),  # when it first did, the vehicle could still stop before the zone
    "last_across": (float, math.nan), "last_walk": (float, math.nan),
    "waited": (bool, False),  # the person has waited (yielded) for a vehicle that had the right of way
    "took_right_of_way": (bool, False),  # ... and then stepped on while the vehicle still had it
    "vehicle_u_crash": (float, math.nan), "pedestrian_u_crash": (float, math.nan),  # the agents' own penalties (s)
    "last_met_s": (float, math.nan),  # the last decision step the pair was met at (Recorder.close_unseen)
}


def taking_right_of_way(waited: np.ndarray, yields: np.ndarray, on_crossing: np.ndarray,
                        vehicle_priority: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(waited, taking)`` of interactions this step, element-wise: a person has waited once it yielded
    to a vehicle with the right of way; it takes a right of way that is not theirs when, having waited,
    it is on the crossing while the vehicle still has it (which breaks the envelope's assumption: the
    vehicle must stop if it still can). Stepping on at a green walk signal, or without having waited
    (first seen on the crossing), is no taking."""
    waited = np.asarray(waited, dtype=bool) | np.asarray(yields, dtype=bool)
    return waited, waited & np.asarray(on_crossing, dtype=bool) & np.asarray(vehicle_priority, dtype=bool)


def vehicle_at_fault(collision: np.ndarray, broke_assumption: np.ndarray, could_stop_then: np.ndarray) -> np.ndarray:
    """A contact the vehicle could have avoided: the person kept to the assumption, or broke it while
    the vehicle could still stop. Element-wise."""
    return collision & (~broke_assumption | could_stop_then)


def judge_person(broke: np.ndarray, could_stop_then: np.ndarray, breaking: np.ndarray, walked_in: np.ndarray,
                 appeared: np.ndarray, vehicle_can_stop: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """This step's ``(pedestrian_broke_assumption, vehicle_could_stop_then)`` of interactions, element-wise:
    a person breaking the assumption for the first time keeps whether the vehicle could still stop
    then; walking into a standing vehicle, or being inserted by SUMO where the vehicle can no longer
    stop (no sensor sees a person before it exists), is never the vehicle's doing."""
    could_stop_then = np.where(breaking & ~broke, vehicle_can_stop, could_stop_then)
    excused = walked_in | (appeared & ~vehicle_can_stop)
    return broke | breaking | excused, could_stop_then & ~excused


class Recorder:
    """Streams decisions and interactions to ``out_dir`` and keeps the counts for the summary.

    The open interactions are rows of column arrays (:attr:`columns`, names of ``_TABLE_COLUMNS``),
    so a decision step updates all its pairs in a few numpy operations; a closed interaction's row
    is written to ``interactions.csv`` and reused. Decision rows go out as record batches.
    """

    def __init__(self, out_dir: Path, decisions: bool = True, compressed: bool = False) -> None:
        out_dir.mkdir(parents=True, exist_ok=True)
        self.out_dir = out_dir
        decisions_path = out_dir / output_name("decisions.csv", compressed)
        for earlier in ("decisions.csv", "decisions.csv.gz"):  # never leave an earlier run's rows beside this run's
            (out_dir / earlier).unlink(missing_ok=True)
        self._decisions_file = None
        if decisions:
            self._decisions_file = gzip.open(decisions_path, "wb") if compressed else decisions_path.open("wb")
            self._decisions_file.write((",".join(DECISION_COLUMNS) + "\n").encode())
        self.records_decisions = decisions
        self._pending: list[dict[str, np.ndarray]] = []  # decision steps' columns not written yet
        self._pending_rows = 0
        self._interactions_file = open_text(out_dir / output_name("interactions.csv", compressed), "w")
        self.interactions = csv.writer(self._interactions_file)
        """Rows in INTERACTION_COLUMNS order."""
        self.interactions.writerow(INTERACTION_COLUMNS)
        self.open: dict[tuple[str, str, str], int] = {}
        """(vehicle, pedestrian, crossing) of each open interaction -> its row in :attr:`columns`."""
        self.columns = {name: np.full(0, default, dtype=dtype) for name, (dtype, default) in _TABLE_COLUMNS.items()}
        self._free: list[int] = []
        self._keys: list[tuple[str, str, str] | None] = []
        """Each row's key while its interaction is open."""
        self.finished = {"interactions": 0, "games_played": 0, "near_misses": 0, "collisions": 0,
                         "collisions_sumo": 0, "collisions_geometric": 0, "collisions_vehicle_at_fault": 0, "collisions_vehicle_at_fault_unconfirmed": 0,
                         "collisions_pedestrian_caused": 0, "emergency_stops": 0, "envelope_brakes": 0}
        self.games_played = 0
        self._next_id = 0

    def lookup(self, keys: list[tuple[str, str, str]]) -> np.ndarray:
        """The row of the open interaction of each key (vehicle, pedestrian, crossing); -1 where none."""
        get = self.open.get
        return np.array([get(key, -1) for key in keys], dtype=np.int64)

    def rows(self, keys: list[tuple[str, str, str]], time_s: float, vehicle_controlled: np.ndarray,
             known: np.ndarray | None = None) -> np.ndarray:
        """The rows of the open interactions of ``keys``, opened if new (``known``: their :meth:`lookup`
        if made already), and marked as met at ``time_s`` (:meth:`close_unseen`)."""
        rows = self.lookup(keys) if known is None else np.array(known, dtype=np.int64)
        new = np.flatnonzero(rows < 0)
        if len(new):
            if len(new) > len(self._free):
                self._grow(len(new) - len(self._free))
            fresh = np.array([self._free.pop() for _ in range(len(new))])
            for i, row in zip(new.tolist(), fresh.tolist()):
                self.open[keys[i]] = row
                self._keys[row] = keys[i]
            for name, (_, default) in _TABLE_COLUMNS.items():
                self.columns[name][fresh] = default
            self.columns["interaction_id"][fresh] = np.arange(self._next_id, self._next_id + len(new))
            self.columns["start_time_s"][fresh] = time_s
            self.columns["vehicle_controlled"][fresh] = np.asarray(vehicle_controlled, dtype=bool)[new]
            self._next_id += len(new)
            rows[new] = fresh
        self.columns["last_met_s"][rows] = time_s
        return rows

    def close_unseen(self, time_s: float) -> None:
        """Finish every open interaction that was not met at ``time_s``."""
        open_rows = np.fromiter(self.open.values(), dtype=np.int64, count=len(self.open))
        unseen = open_rows[self.columns["last_met_s"][open_rows] != time_s]
        self.close([self._keys[row] for row in unseen.tolist()], time_s)

    def _grow(self, at_least: int) -> None:
        size = len(self.columns["interaction_id"])
        added = max(at_least, size, 256)
        for name, (dtype, default) in _TABLE_COLUMNS.items():
            self.columns[name] = np.concatenate([self.columns[name], np.full(added, default, dtype=dtype)])
        self._free.extend(range(size + added - 1, size - 1, -1))
        self._keys.extend([None] * added)

    def write_decisions(self, columns: dict[str, np.ndarray]) -> None:
        """Append decision rows, one per element of the arrays of ``columns`` (every name of
        ``DECISION_COLUMNS``); NaN numbers are written empty. Rows are kept as numpy columns and
        written in batches of about :data:`DECISION_BATCH_ROWS` (converting and writing cost mostly
        per call), and at :meth:`close_all`."""
        self._pending.append({name: columns[name] for name in DECISION_COLUMNS})
        self._pending_rows += len(columns[DECISION_COLUMNS[0]])
        if self._pending_rows >= DECISION_BATCH_ROWS:
            self._write_pending()

    def _write_pending(self) -> None:
        import pyarrow as pa
        import pyarrow.csv as pa_csv

        if self._pending:
            arrays = []
            for name in DECISION_COLUMNS:
                values = np.concatenate([step[name] for step in self._pending])
                if values.dtype.kind == "f":
                    arrays.append(pa.array(values, mask=np.isnan(values)))
                else:  # pyarrow reads a list of str far faster than an object array
                    arrays.append(pa.array(values.tolist() if values.dtype == object else values))
            batch = pa.RecordBatch.from_arrays(arrays, names=DECISION_COLUMNS)
            pa_csv.write_csv(batch, self._decisions_file, pa_csv.WriteOptions(include_header=False))
        self._pending, self._pending_rows = [], 0

    def close(self, keys: list[tuple[str, str, str]], time_s: float) -> None:
        """Finish interactions: write their rows and add them to the counts."""
        if not keys:
            return
        rows = np.array([self.open.pop(key) for key in keys])
        c = {name: column[rows] for name, column in self.columns.items()}
        collision = c["collision_sumo"] | c["collision_geometric"]
        # the judge blames the vehicle; a contact counts at its fault only where SUMO's collision output has it
        blamed = vehicle_at_fault(collision, c["pedestrian_broke_assumption"], c["vehicle_could_stop_then"])
        at_fault = blamed & c["collision_sumo"]
        seen = c["vehicle_action"] != 0  # a decision was recorded: its first one's numbers are shown
        shown = lambda values: np.where(seen, values, "").tolist()
        texts = lambda values: ["" if value != value else f"{value:.4f}" for value in values.tolist()]  # NaN: empty
        flags = lambda values: values.astype(int).tolist()
        rounded = lambda values, digits: values.round(digits).tolist()
        columns = {
            "interaction_id": c["interaction_id"].tolist(), "vehicle_id": [k[0] for k in keys], "pedestrian_id": [k[1] for k in keys],
            "crossing_id": [k[2] for k in keys], "start_time_s": c["start_time_s"].tolist(), "end_time_s": [time_s] * len(keys),
            "vehicle_controlled": flags(c["vehicle_controlled"]), "decisions": c["decisions"].tolist(), "games_played": c["games_played"].tolist(),
            "vehicle_boxes": shown(c["vehicle_boxes"]), "pedestrian_boxes": shown(c["pedestrian_boxes"]),
            "vehicle_yield_prob": texts(c["vehicle_yield_prob"]), "pedestrian_yield_prob": texts(c["pedestrian_yield_prob"]),
            "vehicle_action": [FIRST_ACTIONS[a] for a in c["vehicle_action"].tolist()],
            "pedestrian_action": [FIRST_ACTIONS[a] for a in c["pedestrian_action"].tolist()],
            "vehicle_slow_steps": c["vehicle_slow_steps"].tolist(), "pedestrian_slow_steps": c["pedestrian_slow_steps"].tolist(),
            "vehicle_min_speed_mps": rounded(c["vehicle_min_speed_mps"], 4), "pedestrian_min_speed_mps": rounded(c["pedestrian_min_speed_mps"], 4),
            "passed_first": [PASSED_FIRST[p] for p in c["passed_first"].tolist()], "min_separation_m": rounded(c["min_separation_m"], 3),
            "near_miss": flags(c["near_miss"]), "collision_sumo": flags(c["collision_sumo"]),
            "collision_geometric": flags(c["collision_geometric"]), "collision": flags(collision),
            "envelope_brake": flags(c["envelope_brake"]), "emergency_stop": flags(c["emergency_stop"]),
            "pedestrian_broke_assumption": flags(c["pedestrian_broke_assumption"]), "collision_vehicle_at_fault": flags(at_fault),
            "vehicle_u_crash": rounded(c["vehicle_u_crash"], 4), "pedestrian_u_crash": rounded(c["pedestrian_u_crash"], 4),
            "pedestrian_took_right_of_way": flags(c["took_right_of_way"]),
        }
        self.interactions.writerows(zip(*(columns[name] for name in INTERACTION_COLUMNS)))
        self._free.extend(rows.tolist())
        counts, total = self.finished, lambda values: int(np.sum(values))
        counts["interactions"] += len(keys)
        counts["games_played"] += total(c["games_played"] > 0)
        counts["near_misses"] += total(c["near_miss"])
        counts["collisions"] += total(collision)
        counts["collisions_sumo"] += total(c["collision_sumo"])
        counts["collisions_geometric"] += total(c["collision_geometric"])
        counts["collisions_vehicle_at_fault"] += total(at_fault)
        counts["collisions_vehicle_at_fault_unconfirmed"] += total(blamed & ~c["collision_sumo"])
        counts["collisions_pedestrian_caused"] += total(c["collision_sumo"]) - total(at_fault)
        counts["emergency_stops"] += total(c["emergency_stop"])
        counts["envelope_brakes"] += total(c["envelope_brake"])

    def close_all(self, time_s: float) -> None:
        self.close(list(self.open), time_s)
        self._write_pending()
        for handle in (self._decisions_file, self._interactions_file):
            if handle:
                handle.flush()

    def shutdown(self) -> None:
        for handle in (self._decisions_file, self._interactions_file):
            if handle:
                handle.close()


def _text(value: float) -> str:
    """A number as CSV text with 4 decimals; empty where NaN (no game, no command)."""
    return "" if value != value else f"{value:.4f}"


AGENT_STATES = ("completed", "unfinished", "undeparted")
"""An agent at the end of a run: arrived; on its way; or (a vehicle) still waiting to enter the net."""


def agent_delays(tripinfo: Path, agents_csv: Path) -> dict[str, Any]:
    """Per-agent delay (s) from SUMO's tripinfo, written to ``agents_csv``; returns the summary figures.

    Every agent whose departure time came within the run counts, with the delay it had so far:

    - a vehicle: ``timeLoss + departDelay``, time lost against free flow plus time waited to enter
      (``--tripinfo-output.write-unfinished`` writes those on their way with their losses so far;
      ``--tripinfo-output.write-undeparted`` those still waiting to enter, ``depart="-1"`` and
      ``departDelay`` the wait so far);
    - a person: its walks' ``timeLoss``; SUMO 1.28 writes ``timeLoss="0.00"`` for a walk not yet ended,
      so such a walk counts its ``waitingTime`` (time stood still), a lower bound: on ended walks of an
      overloaded crossing timeLoss exceeded it by 0.35 to 2.35 s. SUMO also writes the people it has
      loaded whose departure time has not come, with ``depart="-1"`` and no walk: they are left out
      (it inserts walkers on their step whatever the crowd: there is no waiting to enter).

    A person's waiting time is its walks' ``waitingTime`` summed, ended or not: the time it stood
    still, what a policy that lets cars through by stopping people costs them, apart from the
    slower walking its timeLoss counts as well.
    """
    rows = []
    if tripinfo.exists():
        try:
            with open_text(tripinfo) as handle:
                root = ET.parse(handle).getroot()
        except (ET.ParseError, EOFError, gzip.BadGzipFile):  # cut short by a killed run: what was written counts
            root = ET.Element("tripinfos")
        for trip in root.iter("tripinfo"):
            departed = float(trip.get("depart")) >= 0
            state = "completed" if float(trip.get("arrival", "-1")) >= 0 else "unfinished" if departed else "undeparted"
            rows.append({"agent_id": trip.get("id"), "kind": "vehicle", "state": state, "completed": int(state == "completed"),
                         "depart_s": float(trip.get("depart")) if departed else None, "duration_s": float(trip.get("duration")),
                         "delay_s": float(trip.get("timeLoss")) + max(float(trip.get("departDelay", "0")), 0.0)})
        for person in root.iter("personinfo"):
            walks = person.findall("walk")
            if float(person.get("depart")) < 0:
                continue
            ended = [float(w.get("arrival", "-1")) >= 0 for w in walks]
            waited = [float(w.get("waitingTime", "0")) for w in walks]
            lost = [float(w.get("timeLoss", "0")) if done else max(float(w.get("timeLoss", "0")), wait)
                    for w, done, wait in zip(walks, ended, waited)]
            completed = bool(walks) and all(ended)
            rows.append({"agent_id": person.get("id"), "kind": "pedestrian", "state": "completed" if completed else "unfinished",
                         "completed": int(completed), "depart_s": float(person.get("depart")),
                         "duration_s": sum(float(w.get("duration", "0")) for w in walks), "delay_s": sum(lost),
                         "waiting_s": sum(waited)})
    with open_text(agents_csv, "w") as handle:
        writer = csv.DictWriter(handle, AGENT_COLUMNS)
        writer.writeheader()
        writer.writerows(rows)

    def mean(kind: str, column: str) -> float | None:
        values = [r[column] for r in rows if r["kind"] == kind]
        return round(float(np.mean(values)), 3) if values else None

    count = lambda kind, state: sum(r["kind"] == kind and r["state"] == state for r in rows)
    return {
        "vehicles_completed": count("vehicle", "completed"), "vehicles_unfinished": count("vehicle", "unfinished"),
        "vehicles_undeparted": count("vehicle", "undeparted"),
        "pedestrians_completed": count("pedestrian", "completed"), "pedestrians_unfinished": count("pedestrian", "unfinished"),
        "vehicle_mean_delay_s": mean("vehicle", "delay_s"),
        "pedestrian_mean_delay_s": mean("pedestrian", "delay_s"),
        "pedestrian_mean_waiting_s": mean("pedestrian", "waiting_s"),
    }


def write_summary(path: Path, summary: dict[str, Any]) -> None:
    """Write ``summary.json`` atomically: a reader (a resumed sweep) sees the old file or the whole new one."""
    partial = path.with_name(path.name + ".partial")
    partial.write_text(json.dumps(summary, indent=2) + "\n")
    os.replace(partial, path)
