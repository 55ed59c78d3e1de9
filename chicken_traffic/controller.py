"""The decision module: live positions in, a FAST/SLOW speed decision out.

SUMO, highway-env and the ROS 2 node all call this code (paper, section 2.3):

1. predict the pedestrian's path as a straight line along its current velocity;
2. find the first crossing with the vehicle's planned path ahead of it (the conflict point);
3. compare both arrival times at FAST speed: the state is *interesting* (a game is played) when
   they differ by less than ``pass_time``, the time one needs to pass the other;
4. quantise both distances into boxes and play the game on the diagonal state ``(n, n)`` with
   ``n = min(vehicle_boxes, pedestrian_boxes)``, the more urgent of the two counts (the players
   are assumed to perceive their quantised distances as equal), raised to 2 when smaller since
   the cells below are terminal: ``(2, 2)`` is the last decision before the crash boxes;
5. draw the controlled agent's action from its equilibrium yield probability: SLOW multiplies its
   commanded speed by ``slow_multiplier`` (0.5), FAST leaves it unchanged.

The game puts the pedestrian as player Y and the vehicle as player X, as the pod's node did.
Every decision is Markovian: no history is kept but the random generator's state.

Safety invariant: ``speed_multiplier`` is always ``1.0`` or ``slow_multiplier`` (in (0, 1]), so
a modulated speed is never faster than the command it modulates.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, fields
from functools import cached_property
from typing import Any

import numpy as np

from chicken_traffic.errors import ChickenInputError, shown
from chicken_traffic.geometry import first_conflict
from chicken_traffic.settings import COORDINATE_LIMIT, checked_choice, checked_integer, checked_number, pass_time
from chicken_traffic.solver import VALUE_LIMIT, X, Y, Solution, solve, solve_many

FAST, SLOW = "FAST", "SLOW"

VELOCITY_LIMIT = 1e3
"""Largest pedestrian speed accepted, in m/s."""
RESOLUTION = 1e-6
"""Smallest box (m) and speed (m/s) accepted: box counts and times of distances up to the
coordinate limit stay below 1e13, exact in a float and far inside an int64."""
MAX_BOXES_LIMIT = 20000
"""Largest ``max_boxes``: the horizon of the decision module and of the fit's states."""
SETTING_RANGES = {
    "u_crash": (0.0, VALUE_LIMIT, "s"), "pedestrian_u_crash": (0.0, VALUE_LIMIT, "s"), "u_time": (0.0, VALUE_LIMIT, "s"),
    "vehicle_fast_speed": (RESOLUTION, VELOCITY_LIMIT, "m/s"), "pedestrian_fast_speed": (RESOLUTION, VELOCITY_LIMIT, "m/s"),
    "vehicle_box": (RESOLUTION, COORDINATE_LIMIT, "m"), "pedestrian_box": (RESOLUTION, COORDINATE_LIMIT, "m"),
    "slow_multiplier": (0.0, 1.0, ""),
}
"""``(low, high, unit)`` of each numeric setting: ``low`` excluded for 0, included otherwise."""
PASS_TIME_LIMIT = COORDINATE_LIMIT / RESOLUTION
"""Largest ``pass_time`` in seconds: the time of the longest distance at the slowest speed."""

# Why no game is played, or that one is: Decision.reason
PLAYED = "game"
NO_CONFLICT = "no-conflict"
STATIONARY = "pedestrian-stationary"
NOT_INTERESTING = "not-interesting"
BEYOND_HORIZON = "beyond-horizon"


@dataclass(frozen=True)
class ControllerConfig:
    """Every setting of :class:`ChickenController`; defaults are the pod's (docs/model.md)."""

    u_crash: float = 100.0
    """The vehicle's crash penalty in seconds (positive)."""
    pedestrian_u_crash: float | None = None
    """The pedestrian's crash penalty in seconds; None: the same as ``u_crash``."""
    u_time: float = 1.0
    """Cost of one tick (about one second)."""
    vehicle_fast_speed: float = 0.2
    """m/s; the pod's firmware limit."""
    pedestrian_fast_speed: float = 0.4
    """m/s; walking slowed about 3.5x by the experiment's protocol."""
    vehicle_box: float = 0.08
    """Metres per vehicle box: two boxes a second at FAST."""
    pedestrian_box: float = 0.2
    """Metres per pedestrian box: two boxes a second at FAST."""
    pass_time: float | str | None = None
    """Seconds. None (or "boxes"): the time the slower agent takes to cross one box of its own at FAST,
    ``max(vehicle_box / vehicle_fast_speed, pedestrian_box / pedestrian_fast_speed)``: each
    agent occupies one box of the quantised world, and the first must leave the conflict box
    before the second enters it. With the defaults that is 0.5 s, what the pod used."""
    slow_multiplier: float = 0.5
    """Speed factor of SLOW, in (0, 1]."""
    min_pedestrian_speed: float = 0.05
    """m/s; a slower pedestrian has no heading to predict, so no game is played."""
    max_boxes: int = 2000
    """Conflicts further than this many boxes (of either agent) are beyond the horizon: no game."""
    role: str = "vehicle"
    """Whose action is drawn: "vehicle" (the default) or "pedestrian" (a simulated pedestrian)."""
    seed: int | None = None
    """Seed of the numpy Generator the actions are drawn with."""

    def __post_init__(self) -> None:
        for name, (low, high, unit) in SETTING_RANGES.items():
            checked_number(name, getattr(self, name), low, high, low_inclusive=low > 0, unit=unit, kind="controller",
                           optional=name == "pedestrian_u_crash")
        checked_number("min_pedestrian_speed", self.min_pedestrian_speed, 0.0, VELOCITY_LIMIT, low_inclusive=True, unit="m/s",
                       kind="controller")
        checked_integer("max_boxes", self.max_boxes, 3, MAX_BOXES_LIMIT, kind="controller")
        checked_choice("role", self.role, ("vehicle", "pedestrian"), kind="controller")
        checked_integer("seed", self.seed, 0, None, kind="controller", optional=True)
        self.effective_pass_time  # checks pass_time

    @cached_property
    def effective_pass_time(self) -> float:
        """``pass_time`` in seconds; None or "boxes": the slower agent's time to cross one box of its own at FAST."""
        return pass_time(self.pass_time, boxes=(self.vehicle_box, self.vehicle_fast_speed, self.pedestrian_box, self.pedestrian_fast_speed),
                         bodies=None, high=PASS_TIME_LIMIT, kind="controller")

    @property
    def penalties(self) -> tuple[float, float]:
        """``(pedestrian, vehicle)``: the order of the game's players (Y, X)."""
        pedestrian = self.u_crash if self.pedestrian_u_crash is None else self.pedestrian_u_crash
        return (float(pedestrian), float(self.u_crash))


@dataclass(frozen=True)
class Decision:
    """One decision. Distances, times and probabilities are None when no conflict exists."""

    interesting: bool
    action: str
    speed_multiplier: float
    reason: str
    vehicle_boxes: int | None
    pedestrian_boxes: int | None
    game_boxes: int | None
    """n of the diagonal state (n, n) the game was played on."""
    vehicle_yield_prob: float | None
    pedestrian_yield_prob: float | None
    conflict_point: tuple[float, float] | None
    vehicle_distance: float | None
    pedestrian_distance: float | None
    vehicle_time: float | None
    pedestrian_time: float | None
    pedestrian_index: int | None = None
    """Which pedestrian :meth:`ChickenController.decide_many` chose."""

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def no_game(cls, reason: str) -> Decision:
        """FAST at full speed, nothing measured: ``reason`` says why."""
        measured = {f.name: None for f in fields(cls) if f.name not in ("interesting", "action", "speed_multiplier", "reason")}
        return cls(interesting=False, action=FAST, speed_multiplier=1.0, reason=reason, **measured)


@dataclass(frozen=True)
class BatchDecision:
    """Decisions for K independent pairs as arrays of shape (K,) (conflict_point: (K, 2)).

    Integer box counts are -1 and floats NaN where there is no conflict.
    """

    interesting: np.ndarray
    action: np.ndarray
    speed_multiplier: np.ndarray
    reason: np.ndarray
    vehicle_boxes: np.ndarray
    pedestrian_boxes: np.ndarray
    game_boxes: np.ndarray
    vehicle_yield_prob: np.ndarray
    pedestrian_yield_prob: np.ndarray
    conflict_point: np.ndarray
    vehicle_distance: np.ndarray
    pedestrian_distance: np.ndarray
    vehicle_time: np.ndarray
    pedestrian_time: np.ndarray

    def __len__(self) -> int:
        return len(self.interesting)

    def __getitem__(self, index: int) -> Decision:
        def number(array: np.ndarray, cast: type) -> Any:
            value = array[index]
            return None if (value < 0 if cast is int else not np.isfinite(value)) else cast(value)

        point = self.conflict_point[index]
        return Decision(
            interesting=bool(self.interesting[index]),
            action=str(self.action[index]),
            speed_multiplier=float(self.speed_multiplier[index]),
            reason=str(self.reason[index]),
            vehicle_boxes=number(self.vehicle_boxes, int),
            pedestrian_boxes=number(self.pedestrian_boxes, int),
            game_boxes=number(self.game_boxes, int),
            vehicle_yield_prob=number(self.vehicle_yield_prob, float),
            pedestrian_yield_prob=number(self.pedestrian_yield_prob, float),
            conflict_point=(float(point[0]), float(point[1])) if np.all(np.isfinite(point)) else None,
            vehicle_distance=number(self.vehicle_distance, float),
            pedestrian_distance=number(self.pedestrian_distance, float),
            vehicle_time=number(self.vehicle_time, float),
            pedestrian_time=number(self.pedestrian_time, float),
        )


def _points(name: str, value: Any, count: int | None = None) -> np.ndarray:
    """``value`` as a float array of shape (K, 2) (a single point gives K = 1), checked finite."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ChickenInputError(f"{name} must be numbers (x, y) in metres, got {value!r}") from None
    if array.ndim == 1:
        array = array[None, :]
    if array.ndim != 2 or array.shape[1] != 2:
        raise ChickenInputError(f"{name} must be an (x, y) pair or an array of shape (K, 2), got shape {array.shape}")
    if count is not None and len(array) != count:
        raise ChickenInputError(f"{name} has {len(array)} rows, expected {count} (one per pair)")
    _check_finite(name, array, COORDINATE_LIMIT)
    return array


def _check_finite(name: str, array: np.ndarray, limit: float) -> None:
    if not np.all(np.isfinite(array)):
        raise ChickenInputError(f"{name} contains NaN or infinite values")
    if array.size and np.max(np.abs(array)) > limit:
        raise ChickenInputError(f"{name} has magnitudes above {limit:g}; allowed: |value| <= {limit:g}")


def _paths(value: Any, count: int) -> np.ndarray:
    """One shared path (M, 2), K paths (K, M, 2), or a list of K paths of any lengths, as (K, M, 2).

    Shorter paths are padded with their last point: zero-length segments are ignored.
    """
    try:
        paths = np.asarray(value, dtype=float)
    except (TypeError, ValueError):  # ragged: a list of paths of different lengths
        if not isinstance(value, Sequence) or len(value) != count:
            raise ChickenInputError(f"vehicle paths must be one path or {count} paths of (x, y) points") from None
        arrays = [_checked_path(f"vehicle path {index}", path) for index, path in enumerate(value)]
        longest = max(len(array) for array in arrays)
        return np.stack([np.concatenate([a, np.repeat(a[-1:], longest - len(a), axis=0)]) for a in arrays])
    if paths.ndim == 2:
        return np.broadcast_to(_checked_path("vehicle path", paths), (count, *paths.shape))
    if paths.ndim != 3 or len(paths) != count:
        raise ChickenInputError(f"vehicle paths must be one path (M, 2) or {count} paths (K, M, 2), got shape {paths.shape}")
    _checked_path("vehicle paths", paths)
    return paths


def _checked_path(name: str, path: Any) -> np.ndarray:
    """``path`` (or a stack of paths, (..., M, 2)) as floats, with at least 2 points and some length."""
    try:
        array = np.asarray(path, dtype=float)
    except (TypeError, ValueError):
        raise ChickenInputError(f"{name} must be a list of (x, y) points in metres") from None
    if array.ndim < 2 or array.shape[-1] != 2:
        raise ChickenInputError(f"{name} must be a list of (x, y) points in metres, got shape {array.shape}")
    if array.shape[-2] < 2:
        raise ChickenInputError(f"{name} has {array.shape[-2]} point(s); at least 2 are needed")
    _check_finite(name, array, COORDINATE_LIMIT)
    if not np.all(np.any(np.diff(array, axis=-2), axis=(-2, -1))):
        raise ChickenInputError(f"{name} has zero length: all its points are the same")
    return array


class ChickenController:
    """Sequential Chicken speed decisions for a vehicle (or a simulated pedestrian).

    >>> ctl = ChickenController(u_crash=100.0, seed=0)
    >>> d = ctl.decide(vehicle_xy=(0, 0), vehicle_path=[(0, 0), (10, 0)],
    ...                pedestrian_xy=(2, -4), pedestrian_velocity=(0, 0.4))
    >>> d.interesting, d.vehicle_boxes, d.pedestrian_boxes
    (False, 25, 50)
    """

    def __init__(self, **config: Any) -> None:
        allowed = [f.name for f in fields(ControllerConfig)]
        unknown = sorted(set(config) - set(allowed))
        if unknown:
            raise ChickenInputError(f"unknown controller setting(s) {', '.join(unknown)}; allowed: {', '.join(allowed)}")
        self.config = ControllerConfig(**config)
        self.rng = np.random.default_rng(self.config.seed)
        self._solution: Solution = solve(self.config.penalties, size=64, u_time=self.config.u_time)
        self._own: dict[float, np.ndarray] = {}
        """Per-agent penalties met so far -> P(SLOW) on the diagonal of that symmetric game."""

    @staticmethod
    def default_config() -> dict[str, Any]:
        """Every setting and its default, as keyword arguments of the constructor."""
        return asdict(ControllerConfig())

    @property
    def solution(self) -> Solution:
        """The game table in use (it grows when a state beyond it is met)."""
        return self._solution

    def _table(self, largest_state: int) -> Solution:
        if largest_state >= self._solution.size:
            size = min(max(2 * self._solution.size, largest_state + 1), self.config.max_boxes + 1)
            self._solution = solve(self.config.penalties, size=size, u_time=self.config.u_time)
        return self._solution

    def _own_yield_prob(self, u_crash: np.ndarray, boxes: np.ndarray) -> np.ndarray:
        """P(SLOW) at state (n, n), n = ``boxes``, of the symmetric game of each pair's own penalty:
        in a symmetric game both players yield alike on the diagonal, so one column serves both.
        Games not met before, or only on smaller states, are solved together (:func:`solve_many`) up to
        the largest state asked for, and kept."""
        size = max(3, int(boxes.max()) + 1)
        unique, index = np.unique(u_crash, return_inverse=True)
        missing = [u for u in unique.tolist() if u not in self._own or len(self._own[u]) < size]
        for u, table in zip(missing, solve_many(missing, size, self.config.u_time) if missing else ()):
            self._own[u] = np.array(table.diagonal()[0][:, Y])
        return np.stack([self._own[u][:size] for u in unique.tolist()])[index.reshape(-1), boxes]

    def _evaluate(self, vehicle_distance: np.ndarray, pedestrian_distance: np.ndarray, reason: np.ndarray,
                  u_crash: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """Everything of a batch decision but the draw; ``reason`` holds what geometry decided;
        ``u_crash``: each pair's own penalty (each agent plays its own symmetric game), else the config's."""
        cfg = self.config
        vehicle_time = vehicle_distance / cfg.vehicle_fast_speed
        pedestrian_time = pedestrian_distance / cfg.pedestrian_fast_speed
        conflict = np.isfinite(vehicle_distance) & np.isfinite(pedestrian_distance) & (reason == PLAYED)
        safe_vd, safe_pd = np.where(conflict, vehicle_distance, 0.0), np.where(conflict, pedestrian_distance, 0.0)
        vehicle_boxes = np.where(conflict, np.floor(safe_vd / cfg.vehicle_box), -1).astype(np.int64)
        pedestrian_boxes = np.where(conflict, np.floor(safe_pd / cfg.pedestrian_box), -1).astype(np.int64)
        reason = np.where(conflict | (reason != PLAYED), reason, NO_CONFLICT)

        close_in_time = np.abs(np.where(conflict, vehicle_time - pedestrian_time, np.inf)) < cfg.effective_pass_time
        reason = np.where(conflict & ~close_in_time, NOT_INTERESTING, reason)
        within = np.maximum(vehicle_boxes, pedestrian_boxes) <= cfg.max_boxes
        reason = np.where(conflict & close_in_time & ~within, BEYOND_HORIZON, reason)
        interesting = conflict & close_in_time & within

        game_boxes = np.where(interesting, np.maximum(np.minimum(vehicle_boxes, pedestrian_boxes), 2), -1)
        probs = np.full((len(game_boxes), 2), np.nan)
        if interesting.any() and u_crash is not None:
            probs[interesting] = self._own_yield_prob(u_crash[interesting], game_boxes[interesting])[:, None]
        elif interesting.any():
            probs[interesting] = self._table(int(game_boxes.max())).diagonal()[0][game_boxes[interesting]]
        return {
            "interesting": interesting,
            "reason": reason,
            "vehicle_boxes": vehicle_boxes,
            "pedestrian_boxes": pedestrian_boxes,
            "game_boxes": game_boxes,
            "vehicle_yield_prob": probs[:, X],
            "pedestrian_yield_prob": probs[:, Y],
            "vehicle_distance": np.where(conflict, vehicle_distance, np.nan),
            "pedestrian_distance": np.where(conflict, pedestrian_distance, np.nan),
            "vehicle_time": np.where(conflict, vehicle_time, np.nan),
            "pedestrian_time": np.where(conflict, pedestrian_time, np.nan),
        }

    def _draw(self, evaluated: dict[str, np.ndarray], chosen: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Actions and speed multipliers; one uniform draw for each chosen interesting pair."""
        own = evaluated["vehicle_yield_prob"] if self.config.role == "vehicle" else evaluated["pedestrian_yield_prob"]
        slow = np.zeros(len(own), dtype=bool)
        slow[chosen] = self.rng.random(len(chosen)) < own[chosen]
        return np.where(slow, SLOW, FAST), np.where(slow, self.config.slow_multiplier, 1.0)

    def _geometry(self, vehicle_xy: Any, vehicle_paths: Any, pedestrian_xy: Any, pedestrian_velocity: Any) -> tuple[dict[str, np.ndarray], np.ndarray]:
        pedestrians = _points("pedestrian position", pedestrian_xy)
        count = len(pedestrians)
        velocity = _points("pedestrian velocity", pedestrian_velocity, count)
        _check_finite("pedestrian velocity", velocity, VELOCITY_LIMIT)
        vehicles = _points("vehicle position", vehicle_xy)
        if len(vehicles) == 1 and count > 1:
            vehicles = np.repeat(vehicles, count, axis=0)
        elif len(vehicles) != count:
            raise ChickenInputError(f"vehicle position has {len(vehicles)} rows, expected 1 or {count} (one per pair)")
        paths = _paths(vehicle_paths, count)

        speed = np.hypot(velocity[:, 0], velocity[:, 1])
        walking = speed >= max(self.config.min_pedestrian_speed, 1e-9)
        heading = velocity / np.where(walking, speed, 1.0)[:, None]
        vehicle_distance, pedestrian_distance, conflict_xy = first_conflict(paths, vehicles, pedestrians, heading)
        reason = np.where(walking, PLAYED, STATIONARY).astype(object)
        evaluated = self._evaluate(vehicle_distance, pedestrian_distance, reason)
        evaluated["conflict_point"] = np.where(np.isfinite(evaluated["vehicle_distance"])[:, None], conflict_xy, np.nan)
        return evaluated, np.flatnonzero(evaluated["interesting"])

    @staticmethod
    def _batch(evaluated: dict[str, np.ndarray], action: np.ndarray, multiplier: np.ndarray) -> BatchDecision:
        return BatchDecision(action=action, speed_multiplier=multiplier, **evaluated)

    def decide_batch(self, vehicle_xy: Any, vehicle_paths: Any, pedestrian_xy: Any, pedestrian_velocity: Any) -> BatchDecision:
        """Decide for K independent (vehicle, pedestrian) pairs in one vectorised call.

        ``pedestrian_xy`` and ``pedestrian_velocity``: (K, 2). ``vehicle_xy``: (K, 2) or one
        point shared by all. ``vehicle_paths``: one shared path (M, 2), an array (K, M, 2), or a
        list of K paths of any lengths.
        """
        evaluated, interesting = self._geometry(vehicle_xy, vehicle_paths, pedestrian_xy, pedestrian_velocity)
        return self._batch(evaluated, *self._draw(evaluated, interesting))

    def decide_distances(self, vehicle_distance: Any, pedestrian_distance: Any, u_crash: Any = None) -> BatchDecision:
        """Decide for K pairs whose distances to their conflict points are already known.

        For simulators that measure progress along their own lanes (SUMO lane positions). NaN
        marks a pair without conflict; negative distances are not allowed. ``u_crash``: K penalties
        (s), this controller's agent's own in each pair, who then plays the symmetric game with it
        (a population whose agents differ, ``chicken_traffic.penalties``); None: the config's game.
        """
        distances = []
        for name, value in (("vehicle_distance", vehicle_distance), ("pedestrian_distance", pedestrian_distance)):
            try:
                array = np.atleast_1d(np.asarray(value, dtype=float))
            except (TypeError, ValueError):
                raise ChickenInputError(f"{name} must be numbers in metres, got {value!r}") from None
            if array.ndim != 1 or np.any(np.isinf(array)) or np.any(array < 0) or np.any(array > COORDINATE_LIMIT):
                raise ChickenInputError(f"{name} must be a 1-D array of distances in [0, {COORDINATE_LIMIT:g}] m or NaN")
            distances.append(array)
        if len(distances[0]) != len(distances[1]):
            raise ChickenInputError(f"vehicle_distance has {len(distances[0])} values, pedestrian_distance {len(distances[1])}")
        own = None if u_crash is None else _pair_penalties(u_crash, len(distances[0]))
        evaluated = self._evaluate(*distances, np.full(len(distances[0]), PLAYED, dtype=object), own)
        evaluated["conflict_point"] = np.full((len(distances[0]), 2), np.nan)
        return self._batch(evaluated, *self._draw(evaluated, np.flatnonzero(evaluated["interesting"])))

    def decide(self, vehicle_xy: Any, vehicle_path: Any, pedestrian_xy: Any, pedestrian_velocity: Any) -> Decision:
        """Decide for one vehicle (position, planned path) and one pedestrian (position, velocity)."""
        if np.asarray(pedestrian_xy, dtype=object).ndim != 1:
            raise ChickenInputError("pedestrian position must be one (x, y) pair; use decide_many or decide_batch for several")
        return self.decide_batch(vehicle_xy, vehicle_path, pedestrian_xy, pedestrian_velocity)[0]

    def decide_many(self, vehicle_xy: Any, vehicle_path: Any, pedestrians: Sequence[tuple[Any, Any]]) -> Decision:
        """Play the most urgent interesting conflict among several pedestrians.

        ``pedestrians``: ``[(position, velocity), ...]``. Most urgent = earliest vehicle arrival
        at its conflict point; ``pedestrian_index`` says which was chosen (None: no game). Without a
        game, ``reason`` is that of the most urgent conflict (not-interesting or beyond-horizon), else
        the first pedestrian's (no-conflict or pedestrian-stationary).
        """
        if not isinstance(pedestrians, (Sequence, np.ndarray)) or isinstance(pedestrians, str):
            raise ChickenInputError(f"pedestrians must be a list of (position, velocity) pairs, got {shown(pedestrians)}")
        if len(pedestrians) == 0:
            return Decision.no_game(NO_CONFLICT)
        try:
            positions, velocities = zip(*pedestrians)
        except (TypeError, ValueError):
            raise ChickenInputError("pedestrians must be a list of (position, velocity) pairs") from None
        evaluated, interesting = self._geometry(vehicle_xy, vehicle_path, positions, velocities)
        if len(interesting) == 0:  # the reason of the most urgent conflict, else of the first pedestrian
            measured = np.flatnonzero(np.isfinite(evaluated["vehicle_distance"]))
            first = measured[np.argmin(evaluated["vehicle_time"][measured])] if len(measured) else 0
            return Decision.no_game(str(evaluated["reason"][first]))
        chosen = interesting[np.argmin(evaluated["vehicle_time"][interesting])]
        decision = self._batch(evaluated, *self._draw(evaluated, np.array([chosen])))[chosen]
        return Decision(**{**decision.to_dict(), "pedestrian_index": int(chosen)})


BELIEFS = ("own", "shared")


def _pair_penalties(u_crash: Any, count: int) -> np.ndarray:
    try:
        penalties = np.broadcast_to(np.asarray(u_crash, dtype=float), (count,))
    except (TypeError, ValueError, OverflowError):
        raise ChickenInputError(f"u_crash must be one penalty or {count} (one per pair), got {u_crash!r}") from None
    if not np.all(np.isfinite(penalties) & (penalties > 0)):
        raise ChickenInputError("u_crash must be finite penalties > 0 (s)")
    return penalties


def agent_controllers(
    vehicle_u_crash: float,
    pedestrian_u_crash: float,
    *,
    beliefs: str = "own",
    vehicle_seed: int | None = None,
    pedestrian_seed: int | None = None,
    **settings: Any,
) -> tuple[ChickenController, ChickenController]:
    """The vehicle-role and the pedestrian-role controller of a simulation where both agents play.

    ``beliefs="own"`` (the default): each agent plays the symmetric game with its own penalty, as
    the pod did with 100 s and as the paper fitted pedestrians with 3 s, so simulated pedestrians
    behave as the fitted ones. ``"shared"``: both play the one asymmetric game with both penalties
    known; then each agent's yield probabilities are set by the *other's* penalty (see
    :mod:`chicken_traffic.solver`), and a 3 s pedestrian facing a 100 s vehicle yields as a 100 s one.
    """
    checked_choice("beliefs", beliefs, BELIEFS)
    vehicle_belief = vehicle_u_crash if beliefs == "own" else pedestrian_u_crash
    pedestrian_belief = pedestrian_u_crash if beliefs == "own" else vehicle_u_crash
    return (
        ChickenController(u_crash=vehicle_u_crash, pedestrian_u_crash=vehicle_belief, role="vehicle", seed=vehicle_seed, **settings),
        ChickenController(u_crash=pedestrian_belief, pedestrian_u_crash=pedestrian_u_crash, role="pedestrian", seed=pedestrian_seed, **settings),
    )
