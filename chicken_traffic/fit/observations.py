"""Observations: one row per decision step, parsed from named columns (see :mod:`chicken_traffic.fit`)."""

from __future__ import annotations

import difflib
import math
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from chicken_traffic.errors import ChickenInputError
from chicken_traffic.controller import ChickenController
from chicken_traffic.fit.settings import _settings

SLOW, FAST = "SLOW", "FAST"


@dataclass(frozen=True)
class Observations:
    """Decision steps of pedestrians, one array entry each, sorted by subject, crossing, time.

    Unknown values: NaN (floats), -1 (box counts); ``action_known`` marks known actions.
    """

    subject: np.ndarray
    crossing: np.ndarray
    time_s: np.ndarray
    pedestrian_distance_m: np.ndarray
    pedestrian_boxes: np.ndarray
    vehicle_distance_m: np.ndarray
    vehicle_boxes: np.ndarray
    game_boxes: np.ndarray
    interesting: np.ndarray
    slow: np.ndarray
    action_known: np.ndarray

    def __len__(self) -> int:
        return len(self.time_s)

    def take(self, index: np.ndarray) -> Observations:
        """The observations at ``index`` (a boolean mask or integer positions)."""
        return Observations(**{f.name: getattr(self, f.name)[index] for f in fields(self)})

    def crossing_ids(self) -> np.ndarray:
        """One integer per (subject, crossing), in order of appearance of the sorted rows."""
        keys = np.char.add(np.char.add(self.subject.astype(str), "\x1f"), self.crossing.astype(str))
        _, first, inverse = np.unique(keys, return_index=True, return_inverse=True)
        return np.argsort(np.argsort(first))[inverse]


_ALIASES = {
    "subject": ("subject", "pedestrian_id"),
    "crossing": ("crossing", "interaction_id"),
    "time_s": ("time_s", "time"),
    "pedestrian_distance_m": ("pedestrian_distance_m", "pedestrian_distance"),
    "vehicle_distance_m": ("vehicle_distance_m", "vehicle_distance"),
}


FIT_COLUMNS = (*(alias for names in _ALIASES.values() for alias in names), "pedestrian_boxes", "vehicle_boxes",
               "pedestrian_action", "interesting", "game_boxes", "pedestrian_x", "pedestrian_y")
"""Every column the fit reads (aliases included)."""


class UnknownColumnsWarning(UserWarning):
    """Columns the fit does not know, ignored: a misspelt ``pedestrian_action`` would otherwise be
    replaced by actions inferred from the motion without a word. ``columns`` lists them."""

    def __init__(self, message: str, columns: list[str]) -> None:
        super().__init__(message)
        self.columns = columns


def warn_unknown_columns(source: str, names: Iterable[str]) -> list[str]:
    """Warn (:class:`UnknownColumnsWarning`, one line) about the ``names`` that are neither read by
    the fit nor written by this package's other writers (synth's observation files, the SUMO
    runner's decisions.csv), each with its closest known name; returns them."""
    from chicken_traffic.experiment import OBSERVATION_COLUMNS
    from chicken_traffic.sumo.metrics import DECISION_COLUMNS

    known = set(FIT_COLUMNS) | set(OBSERVATION_COLUMNS) | set(DECISION_COLUMNS)
    unknown = [name for name in names if name not in known]
    if unknown:
        named = [f"{name!r} (did you mean {close[0]}?)" if (close := difflib.get_close_matches(name, FIT_COLUMNS, n=1)) else repr(name)
                 for name in unknown]
        warnings.warn(UnknownColumnsWarning(f"{source}: unknown column(s) {', '.join(named)}, ignored; the fit reads "
                                            f"{', '.join(FIT_COLUMNS)}", unknown), stacklevel=3)
    return unknown


def _find(columns: Mapping[str, Any], name: str) -> Any | None:
    for alias in _ALIASES.get(name, (name,)):
        if alias in columns:
            return columns[alias]
    return None


def _floats(name: str, values: Any) -> np.ndarray:
    """``values`` as floats; blanks and None are NaN; anything else unreadable is an error."""
    out = np.empty(len(values))
    for row, value in enumerate(values):
        if value is None or (isinstance(value, str) and value.strip() in ("", "nan", "NaN", "NA")):
            out[row] = np.nan
            continue
        try:
            out[row] = float(value)
        except (TypeError, ValueError):
            raise ChickenInputError(f"column {name}, row {row + 1}: {value!r} is not a number") from None
        if math.isinf(out[row]):
            raise ChickenInputError(f"column {name}, row {row + 1}: infinite values are not allowed")
    return out


def _booleans(name: str, values: Any) -> np.ndarray:
    words = {"true": True, "1": True, "1.0": True, "yes": True, "false": False, "0": False, "0.0": False, "no": False}
    out = np.empty(len(values), dtype=bool)
    for row, value in enumerate(values):
        key = str(value).strip().lower()
        if key not in words:
            raise ChickenInputError(f"column {name}, row {row + 1}: {value!r} is not a boolean; allowed: true/false, 1/0, yes/no")
        out[row] = words[key]
    return out


def _actions(values: Any) -> tuple[np.ndarray, np.ndarray]:
    """(slow, known) from SLOW/FAST text; blanks are unknown."""
    slow, known = np.zeros(len(values), dtype=bool), np.zeros(len(values), dtype=bool)
    for row, value in enumerate(values):
        word = "" if value is None else str(value).strip().upper()
        if word in (SLOW, FAST):
            slow[row], known[row] = word == SLOW, True
        elif word not in ("", "NAN", "NONE", "NA"):
            raise ChickenInputError(f"column pedestrian_action, row {row + 1}: {value!r}; allowed: SLOW, FAST or blank (inferred)")
    return slow, known


def _distance_and_boxes(columns: Mapping[str, Any], who: str, box: float, count: int, required: bool) -> tuple[np.ndarray, np.ndarray]:
    """A player's distances (m) and box counts from whichever of the two columns is given."""
    distance, boxes = _find(columns, f"{who}_distance_m"), columns.get(f"{who}_boxes")
    if distance is not None:
        metres = _floats(f"{who}_distance_m", distance)
        known = np.isfinite(metres) & (metres >= 0)
        return np.where(known, metres, np.nan), np.where(known, np.floor(np.where(known, metres, 0) / box + 1e-9), -1).astype(np.int64)
    if boxes is not None:
        counts = _floats(f"{who}_boxes", boxes)
        known = np.isfinite(counts) & (counts >= 0)
        counts = np.where(known, counts, -1).astype(np.int64)
        return np.where(known, counts * box, np.nan), counts
    if required:
        raise ChickenInputError(f"the data needs a {who}_distance_m or {who}_boxes column")
    return np.full(count, np.nan), np.full(count, -1, dtype=np.int64)


def observations_from_columns(columns: Mapping[str, Sequence[Any]], config: Mapping[str, Any] | None = None) -> Observations:
    """Observations from named columns (see the module docstring); raw tracks are completed.

    Missing ``interesting`` is computed with the decision module's rule from both distances;
    missing actions are inferred from the motion (:func:`infer_slow`).
    """
    settings = _settings(config)
    time = _find(columns, "time_s")
    if time is None or _find(columns, "subject") is None or _find(columns, "crossing") is None:
        raise ChickenInputError(f"the data needs columns subject, crossing and time_s; found: {', '.join(columns) or 'none'}")
    count = len(time)
    if count == 0:
        raise ChickenInputError("the data has no rows")
    times = _floats("time_s", time)
    if not np.all(np.isfinite(times)):
        raise ChickenInputError("column time_s must be a number on every row")
    pedestrian_m, pedestrian_boxes = _distance_and_boxes(columns, "pedestrian", settings["pedestrian_box"], count, required=True)
    vehicle_m, vehicle_boxes = _distance_and_boxes(columns, "vehicle", settings["vehicle_box"], count, required=False)
    action = columns.get("pedestrian_action")
    slow, known = _actions(action) if action is not None else (np.zeros(count, dtype=bool), np.zeros(count, dtype=bool))
    game = columns.get("game_boxes")
    game_boxes = np.nan_to_num(_floats("game_boxes", game), nan=-1).astype(np.int64) if game is not None else np.full(count, -1, dtype=np.int64)
    if "interesting" in columns:
        interesting = _booleans("interesting", columns["interesting"])
    else:
        interesting, computed_game = _interesting(pedestrian_m, vehicle_m, settings)
        game_boxes = np.where(game_boxes >= 0, game_boxes, computed_game)
    observations = Observations(
        subject=np.asarray([str(s) for s in _find(columns, "subject")], dtype=object),
        crossing=np.asarray([str(c) for c in _find(columns, "crossing")], dtype=object),
        time_s=times,
        pedestrian_distance_m=pedestrian_m,
        pedestrian_boxes=pedestrian_boxes,
        vehicle_distance_m=vehicle_m,
        vehicle_boxes=vehicle_boxes,
        game_boxes=game_boxes,
        interesting=interesting & (pedestrian_boxes >= 0),
        slow=slow,
        action_known=known,
    )
    order = np.lexsort((times, observations.crossing_ids()))
    observations = observations.take(order)
    positions = None
    if "pedestrian_x" in columns and "pedestrian_y" in columns:
        positions = np.stack([_floats("pedestrian_x", columns["pedestrian_x"]), _floats("pedestrian_y", columns["pedestrian_y"])], axis=1)[order]
    if not observations.action_known.all():
        inferred, inferable = infer_slow(observations, settings["slow_below_m_s"], positions)
        unknown = ~observations.action_known
        observations = replace(
            observations,
            slow=np.where(unknown, inferred, observations.slow),
            action_known=observations.action_known | (unknown & inferable),
        )
    return observations


def _interesting(pedestrian_m: np.ndarray, vehicle_m: np.ndarray, settings: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """The decision module's interesting flag and game state for known distances."""
    if not np.any(np.isfinite(vehicle_m)):
        raise ChickenInputError("without an interesting column the data needs vehicle_distance_m or vehicle_boxes to compute it")
    controller = ChickenController(
        pedestrian_box=settings["pedestrian_box"], vehicle_box=settings["vehicle_box"],
        pedestrian_fast_speed=settings["pedestrian_fast_speed"], vehicle_fast_speed=settings["vehicle_fast_speed"],
        pass_time=settings["pass_time"], max_boxes=20000, seed=0,
    )
    decision = controller.decide_distances(vehicle_m, pedestrian_m)
    return decision.interesting, decision.game_boxes


def infer_slow(observations: Observations, slow_below_m_s: float, positions: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The pedestrian's action at each row from its speed until the next row of the crossing.

    Returns ``(slow, inferable)``: SLOW where the speed was below ``slow_below_m_s``; a crossing's
    last row (and rows with unknown distance) cannot be inferred. Speed is the displacement of
    ``positions`` (K, 2) when given and finite, else the decrease of the distance to the conflict
    point, over the time to the next row.
    """
    ids = observations.crossing_ids()
    same_crossing = ids[1:] == ids[:-1]
    elapsed = np.diff(observations.time_s)
    moved = -np.diff(observations.pedestrian_distance_m)
    if positions is not None:
        step = np.hypot(*np.diff(positions, axis=0).T)
        moved = np.where(np.isfinite(step), step, moved)
    valid = same_crossing & (elapsed > 0) & np.isfinite(moved)
    speed = np.where(valid, moved, 0.0) / np.where(valid, elapsed, 1.0)
    slow = np.append(valid & (speed < slow_below_m_s), False)
    return slow, np.append(valid, False)
