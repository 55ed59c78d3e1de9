"""Fit the pedestrians' crash penalty to their observed yields (paper, section 3).

Pipeline: read observations (:func:`read_observations`: our CSV/Parquet columns, the SUMO
runner's ``decisions.csv``, or ``/chicken_game_info`` ``.mcap`` recordings), filter them as the
paper did (:func:`filter_observations`), fit ``U_crash`` by maximum likelihood
(:func:`fit_u_crash`), and write the numbers and Fig. 7 / Fig. 8 (:func:`write_fit_outputs`).

Observation columns (CSV or Parquet, one row per decision step):

==========================  =====================================================================
``subject``                 who walked (any text)
``crossing``                which crossing of that subject (any text or number)
``time_s`` (or ``time``)    seconds, increasing within a crossing
``pedestrian_distance_m``   pedestrian's distance to the conflict point, metres; or
``pedestrian_boxes``        the same as a box count (``floor(distance / pedestrian_box)``)
``vehicle_distance_m``      vehicle's distance, metres; or ``vehicle_boxes``; needed only to
                            compute ``interesting`` when that column is missing
``pedestrian_action``       ``SLOW`` or ``FAST``; missing or blank: inferred from the motion
``interesting``             true/false (1/0): a game was played; missing: computed
``game_boxes``              optional: n of the state (n, n) the game was played on
``pedestrian_x``, ``_y``    optional map positions, metres: used to infer actions from speed
==========================  =====================================================================

Rows without the interesting flag or the action are *raw tracks*: ``interesting`` comes from the
decision module's rule (:meth:`ChickenController.decide_distances`, FAST arrival times closer than
the pass time), and an action from the speed over the decision period that follows it: SLOW when
the pedestrian moved slower than ``slow_below_m_s`` (default: halfway between the SLOW and FAST
speeds, 0.3 m/s). The speed comes from positions when given, else from distances (box counts give
a coarse speed: one box per 0.5 s period is FAST, none is SLOW). A crossing's last row has no
following period: its action stays unknown and the row is dropped.

The model's prediction is the pedestrian's P(SLOW) at the diagonal state (n, n) of the symmetric
game with penalty ``U_crash`` (:func:`chicken_traffic.curves.diagonal_yield_prob`), n = the
pedestrian's box count as the paper fits it (``state="game"``: the state the decision module played).

*No signal.* A constant yield probability (its own maximum-likelihood value) is the null model.
The fit is reported only when the best penalty beats it by the chi-square(1) 95% criterion,
``2 (LL_best - LL_constant) >= 3.84`` (both models have one free parameter), and its 95% interval
does not span the whole search range. Otherwise ``status`` is ``"no-signal"`` and ``u_crash_best``
is null. Penalties of about 1e5 s and more predict an almost constant yield probability (0.6)
out to 6 m, so such behaviour is "no signal" too: the model explains no more than a constant does.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from chicken_traffic.controller import ChickenController
from chicken_traffic.curves import diagonal_yield_prob, reach_without_yield
from chicken_traffic.errors import ChickenInputError

PAPER_CANDIDATES = (2.0, 3.0, 10.0, 100.0, 1e3, 1e4, 1e6)
"""The penalties (s) the paper shows in Fig. 7."""
CHI2_1DOF_95 = 3.841458820694124
"""95% quantile of chi-square with 1 degree of freedom: the interval is LL >= LL_max - 3.84 / 2."""
GAME_INFO_TOPIC = "/chicken_game_info"
FIT_STATES = ("pedestrian", "game")
SLOW, FAST = "SLOW", "FAST"
_PROBABILITY_FLOOR = 1e-12
"""Keeps log(p) finite where the model gives p = 0 (small penalties, odd boxes)."""


def default_config() -> dict[str, Any]:
    """Every setting of the reading, filtering and fitting, with its default (the pod's numbers)."""
    return {
        "pedestrian_box": 0.2,  # m per pedestrian box
        "vehicle_box": 0.08,  # m per vehicle box
        "pedestrian_fast_speed": 0.4,  # m/s
        "vehicle_fast_speed": 0.2,  # m/s
        "pass_time": None,  # s; None: the decision module's default (0.5 s with these numbers)
        "slow_multiplier": 0.5,  # SLOW speed / FAST speed
        "slow_below_m_s": None,  # inferred action threshold; None: halfway between SLOW and FAST
        "skip_first_m": 2.0,  # dropped start of each crossing (pedestrians accelerating)
        "state": "pedestrian",  # n of the fitted state (n, n): "pedestrian" boxes (paper) or "game"
        "u_bounds": (0.6, 1e6),  # s; below 0.5 s nobody yields at all
        "candidates": PAPER_CANDIDATES,
        "crossing_gap_s": 2.0,  # recordings: a longer silence starts a new crossing
    }


def _settings(config: Mapping[str, Any] | None) -> dict[str, Any]:
    settings = default_config()
    unknown = sorted(set(config or {}) - set(settings))
    if unknown:
        raise ChickenInputError(f"unknown fit setting(s) {', '.join(unknown)}; allowed: {', '.join(settings)}")
    settings.update(config or {})
    for name in ("pedestrian_box", "vehicle_box", "pedestrian_fast_speed", "vehicle_fast_speed", "crossing_gap_s"):
        if not (isinstance(settings[name], (int, float)) and 0 < settings[name] < math.inf):
            raise ChickenInputError(f"{name} must be a number > 0, got {settings[name]!r}")
    if not (isinstance(settings["skip_first_m"], (int, float)) and 0 <= settings["skip_first_m"] < math.inf):
        raise ChickenInputError(f"skip_first_m must be a distance >= 0 in metres, got {settings['skip_first_m']!r}")
    if settings["state"] not in FIT_STATES:
        raise ChickenInputError(f"state must be one of {', '.join(FIT_STATES)}, got {settings['state']!r}")
    low, high = settings["u_bounds"]
    if not 0.5 < low < high < math.inf:
        raise ChickenInputError(f"u_bounds must satisfy 0.5 < low < high < inf (s), got {settings['u_bounds']!r}")
    if settings["slow_below_m_s"] is None:
        settings["slow_below_m_s"] = settings["pedestrian_fast_speed"] * (1 + settings["slow_multiplier"]) / 2
    if not (isinstance(settings["slow_below_m_s"], (int, float)) and 0 < settings["slow_below_m_s"] < math.inf):
        raise ChickenInputError(f"slow_below_m_s must be a speed > 0 in m/s, got {settings['slow_below_m_s']!r}")
    return settings


# ---------------------------------------------------------------------------------------------
# Observations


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


def filter_observations(observations: Observations, config: Mapping[str, Any] | None = None) -> tuple[Observations, dict[str, int]]:
    """The paper's filtering, in its order; returns the kept rows and how many each step removed.

    1. ``first_2m``: rows within ``skip_first_m`` of the crossing's first observed distance
       (pedestrians accelerating);
    2. ``final_box_repeats``: in the crossing's final (nearest) observed box, all rows after the
       first (a pedestrian waiting there would add yields);
    3. ``not_interesting``: rows where no game was played;
    4. ``no_prediction``: fitted state n < 2, the crash cells where the model predicts nothing;
    5. ``action_unknown``: rows whose action could not be read or inferred.
    """
    settings = _settings(config)
    counts = {"recorded": len(observations)}
    ids = observations.crossing_ids()
    distance = observations.pedestrian_distance_m
    start = _first_per_group(ids, distance)
    keep = ~(np.isfinite(distance) & (start[ids] - distance < settings["skip_first_m"] - 1e-9))
    counts["first_2m"] = int(np.sum(~keep))
    kept = observations.take(keep)

    ids = kept.crossing_ids()
    final_box = np.full(ids.max() + 1 if len(ids) else 0, np.iinfo(np.int64).max)
    np.minimum.at(final_box, ids, np.where(kept.pedestrian_boxes >= 0, kept.pedestrian_boxes, np.iinfo(np.int64).max))
    in_final = kept.pedestrian_boxes == final_box[ids]
    first_in_final = np.zeros(len(kept), dtype=bool)
    rows = np.flatnonzero(in_final)
    _, first = np.unique(ids[rows], return_index=True)
    first_in_final[rows[first]] = True
    keep = ~in_final | first_in_final
    counts["final_box_repeats"] = int(np.sum(~keep))
    kept = kept.take(keep)

    counts["not_interesting"] = int(np.sum(~kept.interesting))
    kept = kept.take(kept.interesting)
    state = fitted_state(kept, settings["state"])
    counts["no_prediction"] = int(np.sum(state < 2))
    kept = kept.take(state >= 2)
    counts["action_unknown"] = int(np.sum(~kept.action_known))
    kept = kept.take(kept.action_known)
    counts["kept"] = len(kept)
    return kept, counts


def _first_per_group(ids: np.ndarray, values: np.ndarray) -> np.ndarray:
    """The first finite value of each group (rows are in time order); NaN for none."""
    first = np.full(ids.max() + 1 if len(ids) else 0, np.nan)
    rows = np.flatnonzero(np.isfinite(values))
    groups, earliest = np.unique(ids[rows], return_index=True)
    first[groups] = values[rows[earliest]]
    return first


def fitted_state(observations: Observations, state: str = "pedestrian") -> np.ndarray:
    """n of the diagonal state (n, n) each observation is fitted at.

    ``"pedestrian"``: the pedestrian's box count (the paper's fit). ``"game"``: the state the
    decision module played, ``max(min(vehicle, pedestrian boxes), 2)``, from ``game_boxes`` when
    recorded.
    """
    if state == "pedestrian":
        return observations.pedestrian_boxes
    both = (observations.vehicle_boxes >= 0) & (observations.pedestrian_boxes >= 0)
    computed = np.where(both, np.maximum(np.minimum(observations.vehicle_boxes, observations.pedestrian_boxes), 2), -1)
    return np.where(observations.game_boxes >= 0, observations.game_boxes, computed)


# ---------------------------------------------------------------------------------------------
# Readers


def read_observations(paths: str | Path | Sequence[str | Path], config: Mapping[str, Any] | None = None) -> Observations:
    """Read one or more files: ``.csv`` or ``.parquet`` (our columns or the SUMO runner's
    ``decisions.csv``), ``.mcap`` (``/chicken_game_info`` recordings; subject = file stem).

    Crossings of different files are always different crossings (with several files, each
    crossing is named ``file:crossing``); a subject may walk in several files.
    """
    paths = [Path(paths)] if isinstance(paths, (str, Path)) else [Path(p) for p in paths]
    if not paths:
        raise ChickenInputError("no data files given")
    merged: dict[str, list[Any]] = {}
    for path in paths:
        columns = _read_columns(path, config)
        if merged and set(columns) != set(merged):
            raise ChickenInputError(f"{path} has columns {sorted(columns)}, unlike the files before it ({sorted(merged)})")
        crossing = next((name for name in _ALIASES["crossing"] if name in columns), None)
        if len(paths) > 1 and crossing is not None:
            columns[crossing] = [f"{path}:{value}" for value in columns[crossing]]
        for name, values in columns.items():
            merged.setdefault(name, []).extend(values)
    return observations_from_columns(merged, config)


def _read_columns(path: Path, config: Mapping[str, Any] | None) -> dict[str, list[Any]]:
    suffix = path.suffix.lower()
    if suffix == ".csv":
        return read_csv_columns(path)
    if suffix == ".parquet":
        return read_parquet_columns(path)
    if suffix == ".mcap":
        return read_game_info_columns(path, config)
    raise ChickenInputError(f"{path}: unknown data format {suffix or '(no suffix)'}; allowed: .csv, .parquet, .mcap")


def read_csv_columns(path: str | Path) -> dict[str, list[str]]:
    """A CSV file's columns by header name (values as text)."""
    with Path(path).open(newline="") as handle:
        reader = csv.reader(handle)
        header = next(reader, None)
        if not header:
            raise ChickenInputError(f"{path}: empty file, expected a header row")
        header = [name.strip() for name in header]
        columns: dict[str, list[str]] = {name: [] for name in header}
        for line, row in enumerate(reader, start=2):
            if not row:
                continue
            if len(row) != len(header):
                raise ChickenInputError(f"{path}, line {line}: {len(row)} fields, the header has {len(header)}")
            for name, value in zip(header, row):
                columns[name].append(value)
    return columns


def read_parquet_columns(path: str | Path) -> dict[str, list[Any]]:
    """A Parquet file's columns by name (needs pyarrow)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
    except pa.ArrowInvalid as exc:
        raise ChickenInputError(f"{path}: not a readable Parquet file ({exc})") from None
    return table.to_pydict()


def read_game_info_columns(path: str | Path, config: Mapping[str, Any] | None = None) -> dict[str, list[Any]]:
    """Observation columns from the ``/chicken_game_info`` messages of one ``.mcap`` recording.

    ``pod2_msgs/msg/GameInfo``: player 1 is the vehicle, player 2 the pedestrian. One recording
    is one subject (the file stem). Time is the header stamp (the log time when the stamp is
    zero). A box count of -1 means no conflict (the project's ROS node writes that), a pose at
    exactly (0, 0, 0) no pedestrian position. A crossing ends where messages pause for more than
    ``crossing_gap_s`` or the pedestrian's box count rises more than 2 above its last known value
    (walked back to the start). ``game_played`` is the interesting flag; distances are box counts
    times the box sizes; the pedestrian's action is inferred from the motion of ``player2_pose``
    over the next decision period.
    """
    from mcap.exceptions import McapError
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    settings = _settings(config)
    rows: list[tuple[float, bool, int, int, float, float]] = []
    with Path(path).open("rb") as handle:
        try:
            reader = make_reader(handle, decoder_factories=[DecoderFactory()])
            for _, _, message, info in reader.iter_decoded_messages(topics=[GAME_INFO_TOPIC]):
                stamp = info.header.stamp.sec + info.header.stamp.nanosec * 1e-9
                position = info.player2_pose.position
                origin = position.x == position.y == position.z == 0.0
                rows.append((stamp or message.log_time * 1e-9, bool(info.game_played), int(info.player1discrete),
                             int(info.player2discrete), math.nan if origin else float(position.x), math.nan if origin else float(position.y)))
        except McapError as exc:
            raise ChickenInputError(f"{path}: not a readable mcap recording of {GAME_INFO_TOPIC} ({type(exc).__name__}: {exc})") from None
        except AttributeError as exc:  # another message type on the topic
            raise ChickenInputError(f"{path}: {GAME_INFO_TOPIC} messages are not pod2_msgs/msg/GameInfo ({exc})") from None
    if not rows:
        raise ChickenInputError(f"{path}: no {GAME_INFO_TOPIC} messages")
    rows.sort(key=lambda row: row[0])
    time, played, vehicle_boxes, pedestrian_boxes, x, y = (list(column) for column in zip(*rows))
    crossing, number, last_known = [], 0, None
    for index, boxes in enumerate(pedestrian_boxes):
        rose = boxes >= 0 and last_known is not None and boxes > last_known + 2
        if index and (time[index] - time[index - 1] > settings["crossing_gap_s"] or rose):
            number, last_known = number + 1, None
        last_known = boxes if boxes >= 0 else last_known
        crossing.append(number)
    return {
        "subject": [Path(path).stem] * len(time),
        "crossing": crossing,
        "time_s": time,
        "pedestrian_boxes": pedestrian_boxes,
        "vehicle_boxes": vehicle_boxes,
        "interesting": played,
        "pedestrian_x": x,
        "pedestrian_y": y,
    }


# ---------------------------------------------------------------------------------------------
# Likelihood and fit


@dataclass(frozen=True)
class BoxCounts:
    """Observations grouped by fitted state n: how many, and how many were SLOW."""

    boxes: np.ndarray
    total: np.ndarray
    slow: np.ndarray

    @classmethod
    def of(cls, boxes: np.ndarray, slow: np.ndarray) -> BoxCounts:
        values, inverse = np.unique(np.asarray(boxes, dtype=np.int64), return_inverse=True)
        return cls(values, np.bincount(inverse, minlength=len(values)), np.bincount(inverse, weights=slow, minlength=len(values)).astype(np.int64))


def log_likelihood(u_crash: float, counts: BoxCounts) -> float:
    """Bernoulli log-likelihood of the counted actions under the symmetric game with ``u_crash``.

    Penalties are in ticks (``u_time = 1``): scaling every utility leaves the equilibria alone,
    so another ``u_time`` would only rescale the fitted penalty.
    """
    p = np.clip(diagonal_yield_prob(u_crash, counts.boxes), _PROBABILITY_FLOOR, 1 - _PROBABILITY_FLOOR)
    return float(np.sum(counts.slow * np.log(p) + (counts.total - counts.slow) * np.log1p(-p)))


def constant_log_likelihood(counts: BoxCounts) -> tuple[float, float]:
    """The null model: one yield probability for every state; returns (its MLE, log-likelihood)."""
    slow, total = int(counts.slow.sum()), int(counts.total.sum())
    p = slow / total
    terms = [k * math.log(q) for k, q in ((slow, p), (total - slow, 1 - p)) if k]
    return p, float(sum(terms))


@dataclass(frozen=True)
class FitResult:
    """Maximum-likelihood penalty, its profile-likelihood 95% interval and the no-signal verdict."""

    u_crash_mle: float
    ci95: tuple[float, float]
    """The interval clipped to the search bounds; ``lower_open``/``upper_open``: it reached them."""
    lower_open: bool
    upper_open: bool
    log_likelihood: float
    constant_yield_prob: float
    constant_log_likelihood: float
    candidates: dict[float, float]
    """Log-likelihood of each candidate penalty."""
    counts: BoxCounts
    bounds: tuple[float, float]
    profile_u: np.ndarray
    profile_log_likelihood: np.ndarray
    state: str = "pedestrian"

    @property
    def n_observations(self) -> int:
        return int(self.counts.total.sum())

    @property
    def likelihood_ratio(self) -> float:
        """``2 (LL_best - LL_constant)``: how much better than a constant yield probability."""
        return 2 * (self.log_likelihood - self.constant_log_likelihood)

    @property
    def signal(self) -> bool:
        return bool(self.likelihood_ratio >= CHI2_1DOF_95) and not (self.lower_open and self.upper_open)

    @property
    def status(self) -> str:
        """``fitted``, ``lower-bound``/``upper-bound`` (one end of the interval is open), or ``no-signal``."""
        if not self.signal:
            return "no-signal"
        if self.upper_open:
            return "lower-bound"
        return "upper-bound" if self.lower_open else "fitted"

    def contains(self, u_crash: float) -> bool:
        """Whether the reported interval (open ends unbounded) contains ``u_crash``."""
        low = 0.0 if self.lower_open else self.ci95[0]
        high = math.inf if self.upper_open else self.ci95[1]
        return low <= u_crash <= high


def fit_u_crash(
    boxes: np.ndarray,
    slow: np.ndarray,
    config: Mapping[str, Any] | None = None,
    grid_points: int = 141,
    progress: Callable[[Iterable[float]], Iterable[float]] | None = None,
) -> FitResult:
    """Maximum likelihood of the pedestrians' penalty from states n (>= 2) and SLOW flags.

    A log-spaced grid over ``u_bounds`` finds the best region, golden-section search refines it
    in log space, and bisection finds where the log-likelihood falls 3.84/2 below its maximum on
    each side (the connected profile-likelihood 95% interval around the maximum).
    """
    settings = _settings(config)
    boxes, slow = np.asarray(boxes, dtype=np.int64), np.asarray(slow, dtype=bool)
    if boxes.shape != slow.shape or boxes.ndim != 1:
        raise ChickenInputError(f"boxes and slow must be 1-D and of one length, got shapes {boxes.shape} and {slow.shape}")
    if len(boxes) == 0:
        raise ChickenInputError("no observations to fit: every row was filtered out")
    if boxes.min() < 2:
        raise ChickenInputError(f"states must be n >= 2 boxes (the model predicts nothing in the crash cells), got {boxes.min()}")
    counts = BoxCounts.of(boxes, slow)

    def ll(log_u: float) -> float:
        return log_likelihood(math.exp(log_u), counts)

    low, high = (math.log(b) for b in settings["u_bounds"])
    grid = np.linspace(low, high, grid_points)
    values = np.array([ll(g) for g in (progress(grid) if progress else grid)])
    best = int(np.argmax(values))
    best_log_u, best_ll = _golden_max(ll, grid[max(best - 1, 0)], grid[min(best + 1, grid_points - 1)], grid[best], values[best])
    threshold = best_ll - CHI2_1DOF_95 / 2
    lower, lower_open = _interval_end(ll, grid, values, best, best_log_u, threshold, step=-1)
    upper, upper_open = _interval_end(ll, grid, values, best, best_log_u, threshold, step=+1)
    constant_p, constant_ll = constant_log_likelihood(counts)
    return FitResult(
        u_crash_mle=math.exp(best_log_u),
        ci95=(math.exp(lower), math.exp(upper)),
        lower_open=lower_open,
        upper_open=upper_open,
        log_likelihood=best_ll,
        constant_yield_prob=constant_p,
        constant_log_likelihood=constant_ll,
        candidates={float(u): log_likelihood(float(u), counts) for u in settings["candidates"]},
        counts=counts,
        bounds=tuple(settings["u_bounds"]),
        profile_u=np.exp(grid),
        profile_log_likelihood=values,
        state=settings["state"],
    )


def _golden_max(f: Callable[[float], float], a: float, b: float, best_x: float, best_f: float, tolerance: float = 1e-4) -> tuple[float, float]:
    """Golden-section search for the maximum of ``f`` on [a, b]; never worse than ``best_x``."""
    ratio = (math.sqrt(5) - 1) / 2
    c, d = b - ratio * (b - a), a + ratio * (b - a)
    fc, fd = f(c), f(d)
    while b - a > tolerance:
        if fc >= fd:
            b, d, fd = d, c, fc
            c = b - ratio * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + ratio * (b - a)
            fd = f(d)
    x, fx = (c, fc) if fc >= fd else (d, fd)
    return (x, fx) if fx >= best_f else (best_x, best_f)


def _interval_end(f: Callable[[float], float], grid: np.ndarray, values: np.ndarray, best: int, best_x: float, threshold: float, step: int, tolerance: float = 1e-5) -> tuple[float, bool]:
    """Where ``f`` first falls below ``threshold`` walking from the maximum by ``step``; open if never."""
    index = best + step
    while 0 <= index < len(grid) and values[index] >= threshold:
        index += step
    if not 0 <= index < len(grid):
        return float(grid[0 if step < 0 else -1]), True
    inside = grid[index - step] if index - step != best else best_x
    outside = grid[index]
    while abs(outside - inside) > tolerance:
        middle = (inside + outside) / 2
        inside, outside = (middle, outside) if f(middle) >= threshold else (inside, middle)
    return float(inside), False


# ---------------------------------------------------------------------------------------------
# Empirical curves, report, figures


def beta_posterior(slow: np.ndarray, total: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and standard deviation of P(SLOW) under a flat Beta(1, 1) prior, per box."""
    a, b = slow + 1.0, total - slow + 1.0
    return a / (a + b), np.sqrt(a * b / ((a + b) ** 2 * (a + b + 1)))


def yield_table(result: FitResult, pedestrian_box: float = 0.2) -> list[dict[str, float]]:
    """Per fitted state, far to near: counts, empirical yield probability with its Beta posterior,
    the best fit's prediction, and both reach-without-yield curves over the observed states."""
    counts = result.counts
    order = np.argsort(counts.boxes)[::-1]
    boxes, total, slow = counts.boxes[order], counts.total[order], counts.slow[order]
    empirical = slow / total
    mean, sd = beta_posterior(slow, total)
    model = diagonal_yield_prob(result.u_crash_mle, boxes)
    reach_empirical, reach_model = reach_without_yield(empirical), reach_without_yield(model)
    return [
        {"boxes": int(boxes[i]), "distance_m": round(float(boxes[i] * pedestrian_box), 6), "n": int(total[i]), "slow": int(slow[i]),
         "yield_prob": float(empirical[i]), "posterior_mean": float(mean[i]), "posterior_sd": float(sd[i]),
         "model_yield_prob": float(model[i]), "reach_without_yield": float(reach_empirical[i]), "model_reach_without_yield": float(reach_model[i])}
        for i in range(len(boxes))
    ]


def fit_report(result: FitResult, filter_counts: Mapping[str, int] | None = None, **extra: Any) -> dict[str, Any]:
    """The numbers of ``report.json``; ``u_crash_best`` is null when there is no signal and an
    open end of ``u_crash_ci95`` is null (the data do not bound it within the search range)."""
    signal = result.signal
    return {
        "complete": True,
        "status": result.status,
        "signal": signal,
        "u_crash_best": result.u_crash_mle if signal else None,
        "u_crash_ci95": [None if result.lower_open or not signal else result.ci95[0], None if result.upper_open or not signal else result.ci95[1]],
        "n_observations": result.n_observations,
        "u_crash_mle": result.u_crash_mle,
        "u_crash_mle_ci95_within_bounds": list(result.ci95),
        "ci95_open": [result.lower_open, result.upper_open],
        "search_bounds": list(result.bounds),
        "log_likelihood_best": result.log_likelihood,
        "constant_yield_prob": result.constant_yield_prob,
        "log_likelihood_constant": result.constant_log_likelihood,
        "likelihood_ratio_vs_constant": result.likelihood_ratio,
        "signal_threshold": CHI2_1DOF_95,
        "candidates_log_likelihood": {f"{u:g}": ll for u, ll in result.candidates.items()},
        "slow_share": float(result.counts.slow.sum() / result.counts.total.sum()),
        "fitted_state": result.state,
        "filter_counts": dict(filter_counts or {}),
        **extra,
    }


def write_fit_outputs(result: FitResult, filter_counts: Mapping[str, int], out_dir: str | Path, pedestrian_box: float = 0.2,
                      plots: bool = True, **extra: Any) -> list[Path]:
    """Write ``report.json``, ``yield_by_distance.csv``, ``profile_likelihood.csv`` and (with
    ``plots``) Fig. 7 ``fig7_yield_probability`` and Fig. 8 ``fig8_reach_without_yield`` as PNG
    and SVG into ``out_dir``; returns the paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    table = yield_table(result, pedestrian_box)
    written = [out / "yield_by_distance.csv", out / "profile_likelihood.csv"]
    with written[0].open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(table[0]))
        writer.writeheader()
        writer.writerows(table)
    with written[1].open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["u_crash", "log_likelihood"])
        writer.writerows([f"{u:.6g}", f"{ll:.6f}"] for u, ll in zip(result.profile_u, result.profile_log_likelihood))
    if plots:
        written += plot_fit(result, table, out, pedestrian_box)
    report = fit_report(result, filter_counts, pedestrian_box=pedestrian_box, files=[p.name for p in written], **extra)
    write_json(out / "report.json", report)
    return [out / "report.json", *written]


def write_json(path: Path, data: Mapping[str, Any]) -> None:
    path.write_text(json.dumps(data, indent=2, allow_nan=False) + "\n")


INTERVAL_CURVES = 13
"""Penalties (log-spaced over the 95% interval) whose model curves span the drawn interval band."""


def interval_envelope(result: FitResult, boxes: np.ndarray, curve: Callable[[np.ndarray], np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Pointwise (min, max) of ``curve(diagonal_yield_prob(u, boxes))`` over penalties u spread
    log-evenly across the fit's 95% interval (clipped to the search bounds where it is open)."""
    low, high = result.ci95
    curves = np.array([curve(diagonal_yield_prob(u, boxes)) for u in np.geomspace(low, high, INTERVAL_CURVES)])
    return curves.min(axis=0), curves.max(axis=0)


def _interval_label(result: FitResult) -> str:
    """The interval's legend entry; an open end reads as at most / at least the search bound."""
    low = f"≤{result.ci95[0]:.3g}" if result.lower_open else f"{result.ci95[0]:.3g}"
    high = f"≥{result.ci95[1]:.3g}" if result.upper_open else f"{result.ci95[1]:.3g}"
    return f"95% interval [{low}, {high}] s"


def plot_fit(result: FitResult, table: list[dict[str, float]], out_dir: Path, pedestrian_box: float = 0.2) -> list[Path]:
    """Fig. 7 (empirical yield probability per distance, 1-sd Beta band, best fit with the band of
    its 95% interval, candidates dotted) and Fig. 8 (reach without yield, empirical against the
    model with its band), PNG + SVG. The best fit is red; the candidates take viridis shades, which hold no red."""
    from chicken_traffic.plotting import pyplot, save_figure, style_distance_axes

    plt = pyplot()
    distance = np.array([row["distance_m"] for row in table])
    boxes = np.array([row["boxes"] for row in table])
    near_to_far = np.arange(2, int(boxes.max()) + 1)
    best_label = f"best fit $U_{{crash}}$ = {result.u_crash_mle:.3g} s" + ("" if result.signal else " (no signal)")
    best = {"color": "tab:red", "linestyle": "--", "linewidth": 2}
    written = []

    figure, axes = plt.subplots(figsize=(6.4, 4.2))
    mean, sd = (np.array([row[key] for row in table]) for key in ("posterior_mean", "posterior_sd"))
    axes.fill_between(distance, np.clip(mean - sd, 0, 1), np.clip(mean + sd, 0, 1), color="0.85", label="1 sd Beta posterior")
    axes.plot(distance, [row["yield_prob"] for row in table], color="black", marker=".", label="empirical")
    shades = plt.get_cmap("viridis")(np.linspace(0.1, 0.9, max(len(result.candidates), 1)))
    for u, shade in zip(result.candidates, shades):
        axes.plot(near_to_far * pedestrian_box, diagonal_yield_prob(u, near_to_far), linestyle=":", linewidth=1.2, color=shade,
                  label=f"$U_{{crash}}$ = {u:g} s")
    low, high = interval_envelope(result, near_to_far, lambda p: p)
    axes.fill_between(near_to_far * pedestrian_box, low, high, color="tab:red", alpha=0.2, linewidth=0, label=_interval_label(result))
    axes.plot(near_to_far * pedestrian_box, diagonal_yield_prob(result.u_crash_mle, near_to_far), label=best_label, **best)
    style_distance_axes(axes, "P(pedestrian yields)", f"Yield probability per distance (n = {result.n_observations})")
    written += save_figure(figure, out_dir / "fig7_yield_probability")

    figure, axes = plt.subplots(figsize=(6.4, 4.2))
    low, high = interval_envelope(result, boxes, reach_without_yield)
    axes.fill_between(distance, low, high, color="tab:red", alpha=0.2, linewidth=0, label=_interval_label(result))
    axes.plot(distance, [row["reach_without_yield"] for row in table], color="black", marker=".", label="empirical")
    axes.plot(distance, [row["model_reach_without_yield"] for row in table], label=best_label, **best)
    style_distance_axes(axes, "P(reached without yielding)", "Reaching each distance without yielding (car not yielding)")
    written += save_figure(figure, out_dir / "fig8_reach_without_yield")
    return written


def fit_observations(observations: Observations, config: Mapping[str, Any] | None = None,
                     progress: Callable[[Iterable[float]], Iterable[float]] | None = None) -> tuple[FitResult, dict[str, int]]:
    """Filter and fit: the whole of the paper's analysis on read observations."""
    kept, counts = filter_observations(observations, config)
    return fit_filtered(kept, counts, config, progress), counts


def fit_filtered(kept: Observations, counts: Mapping[str, int], config: Mapping[str, Any] | None = None,
                 progress: Callable[[Iterable[float]], Iterable[float]] | None = None) -> FitResult:
    """Fit the observations :func:`filter_observations` kept; ``counts`` name the filters when none are left."""
    settings = _settings(config)
    if not len(kept):
        raise ChickenInputError(f"no observations left to fit after filtering ({', '.join(f'{k}: {v}' for k, v in counts.items())})")
    return fit_u_crash(fitted_state(kept, settings["state"]), kept.slow, settings, progress=progress)
