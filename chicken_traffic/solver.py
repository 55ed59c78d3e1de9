"""Exact solver of Sequential Chicken (Fox et al.; Soni and Fox), vectorised over table rows.

State ``(y, x)``: boxes left to the conflict point for the row player **Y** and the column
player **X**. Each tick both choose at once SLOW (advance 1 box) or FAST (advance 2 boxes) and
pay ``u_time``. The crash cells (0, 0) and (1, 1) cost each player its crash penalty; a player
who has passed pays nothing more while the other still has its remaining boxes to go at FAST
(``u_time`` per 2 boxes). Everything else is the 2x2 stage game

    payoff(a_Y, a_X) = V(y - a_Y, x - a_X) - u_time,     a in {SLOW = 1 box, FAST = 2 boxes},

valued under one selected Nash equilibrium. Cell ``(y, x)`` depends only on rows ``y - 1`` and
``y - 2``, so a whole row is solved in one numpy step.

Equilibrium selection. The reference (the pod's node) enumerated every equilibrium with
nashpy's support enumeration and kept the one with equal yield probabilities. We keep the
equilibrium minimising ``|P_Y(SLOW) - P_X(SLOW)|``, taking the first in nashpy's order (pure
profiles (SLOW, SLOW), (SLOW, FAST), (FAST, SLOW), (FAST, FAST), then the completely mixed one)
on ties. For equal penalties this is the reference exactly (the mixed equilibrium on the
diagonal, (FAST, FAST) off it); for unequal penalties it takes the unique equilibrium where there
is one and the completely mixed one of a Chicken-structured game. In degenerate stage games
(payoff ties, which only occur at special penalties such as multiples of ``u_time / 2``) the
equilibria form a continuum; only the pure profiles and the completely mixed one are considered.

Mixed-equilibrium consequence: each player's yield probability makes the *other* player
indifferent, so it is fixed by the other player's payoffs. Raising X's crash penalty changes
Y's yield probabilities, not X's own.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from chicken_traffic.errors import ChickenInputError

Y, X = 0, 1
"""Index of each player in the last axis of :attr:`Solution.yield_prob` and :attr:`Solution.value`."""

_CACHE_ENTRIES = 8
STACK_CELLS = 16_384
"""Cells per row of a stack of games solved together (:func:`solve_many`)."""


@dataclass(frozen=True)
class Solution:
    """A solved game table.

    ``yield_prob[y, x]`` is ``(P_Y(SLOW), P_X(SLOW))`` at state ``(y, x)``, NaN at terminal cells
    (any ``y < 2`` or ``x < 2``); ``value[y, x]`` is the expected utility pair ``(V_Y, V_X)``,
    terminal cells included. Both arrays are read-only.
    """

    u_crash: tuple[float, float]
    u_time: float
    yield_prob: np.ndarray
    value: np.ndarray

    @property
    def size(self) -> int:
        return self.yield_prob.shape[0]

    def diagonal(self) -> tuple[np.ndarray, np.ndarray]:
        """``(yield_prob[n, n], value[n, n])`` for n = 0 .. size-1, each of shape (size, 2)."""
        n = np.arange(self.size)
        return self.yield_prob[n, n], self.value[n, n]

    def truncated(self, size: int) -> Solution:
        """The top-left ``size`` x ``size`` table, which is the solution of that size."""
        return Solution(self.u_crash, self.u_time, self.yield_prob[:size, :size], self.value[:size, :size])

    def save(self, path: str | Path) -> None:
        """Write the table to an ``.npz`` file that :meth:`load` reads back."""
        np.savez_compressed(
            path,
            u_crash=np.array(self.u_crash),
            u_time=np.array(self.u_time),
            yield_prob=self.yield_prob,
            value=self.value,
        )

    @classmethod
    def load(cls, path: str | Path) -> Solution:
        try:
            with np.load(path) as data:
                u_crash = tuple(float(u) for u in data["u_crash"])
                arrays = [np.array(data[key]) for key in ("yield_prob", "value")]
                u_time = float(data["u_time"])
        except (OSError, KeyError, ValueError) as exc:
            raise ChickenInputError(f"{path}: not a solution table saved by Solution.save ({exc})") from None
        for array in arrays:
            array.setflags(write=False)
        return cls((u_crash[0], u_crash[1]), u_time, *arrays)


def _check_positive(name: str, value: float) -> float:
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ChickenInputError(f"{name} must be a number > 0 and finite, got {value!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise ChickenInputError(f"{name} must be > 0 and finite, got {value!r}")
    return value


def _penalty_pair(u_crash: float | tuple[float, float]) -> tuple[float, float]:
    if isinstance(u_crash, (tuple, list)):
        if len(u_crash) != 2:
            raise ChickenInputError(f"u_crash must be one penalty or a pair (Y, X), got {len(u_crash)} values")
        return _check_positive("u_crash[0] (player Y)", u_crash[0]), _check_positive("u_crash[1] (player X)", u_crash[1])
    penalty = _check_positive("u_crash", u_crash)
    return penalty, penalty


def terminal_values(size: int, u_crash: tuple[float, float], u_time: float) -> np.ndarray:
    """Values of the terminal cells (``y < 2`` or ``x < 2``); NaN elsewhere.

    Crash (0, 0) and (1, 1): ``(-u_crash_Y, -u_crash_X)``. A player who has passed (its
    boxes 0 or 1 with the other outside the crash cells) pays what is left of its own last
    box, ``u_time / 2`` at box 1, and the other pays its remaining boxes at FAST,
    ``u_time * boxes / 2``.
    """
    value = np.full((size, size, 2), np.nan)
    remaining = u_time * np.arange(size) / 2.0
    value[0, 1:] = np.stack([np.zeros(size - 1), remaining[1:]], axis=-1) * [1, -1]
    value[1, 2:] = np.stack([np.full(size - 2, u_time / 2), remaining[2:]], axis=-1) * -1
    value[1:, 0] = np.stack([remaining[1:], np.zeros(size - 1)], axis=-1) * [-1, 1]
    value[2:, 1] = np.stack([remaining[2:], np.full(size - 2, u_time / 2)], axis=-1) * -1
    value[0, 0] = value[1, 1] = (-u_crash[0], -u_crash[1])
    return value


def select_equilibrium(
    y_gain_vs_slow: np.ndarray, y_gain_vs_fast: np.ndarray, x_gain_vs_slow: np.ndarray, x_gain_vs_fast: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Selected equilibrium ``(p, q)``, P(SLOW) of Y and of X, of many 2x2 stage games at once.

    With payoffs A (Y's) and B (X's), index 0 = SLOW, the games are given by each player's gain
    from SLOW over FAST against each action of the other:
    ``y_gain_vs_slow = A00 - A10``, ``y_gain_vs_fast = A01 - A11``,
    ``x_gain_vs_slow = B00 - B01``, ``x_gain_vs_fast = B10 - B11``.

    Pure profile (a_Y, a_X) is an equilibrium when neither gains by switching, e.g. (SLOW, SLOW)
    when ``y_gain_vs_slow >= 0`` and ``x_gain_vs_slow >= 0``. The completely mixed one makes
    each player indifferent, ``q * y_gain_vs_slow + (1 - q) * y_gain_vs_fast = 0``, so
    ``q = y_gain_vs_fast / (y_gain_vs_fast - y_gain_vs_slow)`` (MODEL.md's
    ``(A11 - A01) / (A00 - A01 - A10 + A11)``) and likewise ``p`` from X's gains; it exists when
    each player's two gains have strictly opposite signs.

    Selection, the smallest ``|p - q|`` first in nashpy's order: (SLOW, SLOW) and (FAST, FAST)
    (|p - q| = 0), then the mixed one (0 < |p - q| < 1), then (SLOW, FAST) and (FAST, SLOW).
    """
    slow_slow = (y_gain_vs_slow >= 0) & (x_gain_vs_slow >= 0)
    fast_fast = (y_gain_vs_fast <= 0) & (x_gain_vs_fast <= 0)
    slow_fast = (y_gain_vs_fast >= 0) & (x_gain_vs_slow <= 0)
    mixed = (y_gain_vs_slow * y_gain_vs_fast < 0) & (x_gain_vs_slow * x_gain_vs_fast < 0)
    p_mixed = x_gain_vs_fast / (x_gain_vs_fast - x_gain_vs_slow)
    q_mixed = y_gain_vs_fast / (y_gain_vs_fast - y_gain_vs_slow)
    # from the lowest priority up; (FAST, SLOW) is what is left
    p, q = slow_fast.astype(float), (~slow_fast).astype(float)
    np.copyto(p, p_mixed, where=mixed)
    np.copyto(q, q_mixed, where=mixed)
    for pure, value in ((fast_fast, 0.0), (slow_slow, 1.0)):
        np.copyto(p, value, where=pure)
        np.copyto(q, value, where=pure)
    return p, q


def _check_size(size: int) -> int:
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 3:
        raise ChickenInputError(f"size must be an integer >= 3, got {size!r}")
    return int(size)


def _solve_stacked(penalties: np.ndarray, size: int, u_time: float) -> list[Solution]:
    """Solve K games, ``penalties`` a (K, 2) array of (Y, X) crash penalties, in stacks of about
    :data:`STACK_CELLS` cells a row: enough games per numpy call to pay its overhead once for many,
    few enough that a row of the stack stays in the processor's cache."""
    games = max(1, STACK_CELLS // size)
    return [table for start in range(0, len(penalties), games) for table in _solve_stack(penalties[start:start + games], size, u_time)]


def _solve_stack(penalties: np.ndarray, size: int, u_time: float) -> list[Solution]:
    """The row recursion of :func:`solve_table` with K games stacked: each numpy step covers a row of
    every game."""
    count = len(penalties)
    # (player, y, game, x): one row of every game is one contiguous block, so each step below is a
    # few numpy calls over K x size cells
    base = np.moveaxis(terminal_values(size, (0.0, 0.0), u_time), -1, 0)
    planes = np.repeat(base[:, :, None], count, axis=2)
    for cell in (0, 1):  # the crash cells are the only terminal values that depend on the penalties
        planes[:, cell, :, cell] = -penalties.T
    probs = np.full((2, size, count, size), np.nan)
    value_y, value_x = planes
    with np.errstate(divide="ignore", invalid="ignore"):  # mixed candidates of games that have none are discarded
        for y in range(2, size):
            # Stage game at (y, x), x = 2 .. size-1: A[a_Y, a_X] = V_Y(y - 1 - a_Y, x - 1 - a_X) - u_time,
            # B likewise from V_X. Slices [1:-1] are column x - 1, [:-2] column x - 2. The -u_time
            # every entry carries moves no equilibrium, so it is paid once at the end.
            a00, a01, a10, a11 = value_y[y - 1, :, 1:-1], value_y[y - 1, :, :-2], value_y[y - 2, :, 1:-1], value_y[y - 2, :, :-2]
            b00, b01, b10, b11 = value_x[y - 1, :, 1:-1], value_x[y - 1, :, :-2], value_x[y - 2, :, 1:-1], value_x[y - 2, :, :-2]
            y_slow, y_fast, x_slow, x_fast = a00 - a10, a01 - a11, b00 - b01, b10 - b11
            p, q = select_equilibrium(y_slow, y_fast, x_slow, x_fast)
            probs[Y, y, :, 2:], probs[X, y, :, 2:] = p, q
            # expected payoffs [p, 1-p] @ M @ [q, 1-q], expanded around the (FAST, FAST) entry
            value_y[y, :, 2:] = a11 + p * y_fast + q * (a10 - a11 + p * (y_slow - y_fast)) - u_time
            value_x[y, :, 2:] = b11 + p * (b01 - b11) + q * (x_fast + p * (x_slow - x_fast)) - u_time
    # (game, y, x, player) views
    yield_prob, value = probs.transpose(2, 1, 3, 0), planes.transpose(2, 1, 3, 0)
    yield_prob.setflags(write=False)
    value.setflags(write=False)
    return [Solution((float(py), float(px)), u_time, yield_prob[k], value[k]) for k, (py, px) in enumerate(penalties.tolist())]


def solve_table(u_crash: float | tuple[float, float] = 100.0, size: int = 30, u_time: float = 1.0) -> Solution:
    """Solve the game without the cache; see :func:`solve`."""
    penalties = _penalty_pair(u_crash)
    u_time = _check_positive("u_time", u_time)
    return _solve_stacked(np.array([penalties]), _check_size(size), u_time)[0]


_solved: OrderedDict[tuple[float, float, float], Solution] = OrderedDict()


def solve(u_crash: float | tuple[float, float] = 100.0, size: int = 30, u_time: float = 1.0) -> Solution:
    """Solve Sequential Chicken on a ``size`` x ``size`` table of states.

    ``u_crash`` is the crash penalty in seconds as the paper writes it (positive; the utility is
    its negative): one number for both players, or a pair ``(penalty_Y, penalty_X)``. Y is the
    row player (first index of the state, ``[..., 0]``), X the column player. The decision
    module puts the pedestrian as Y and the vehicle as X, as the pod's node did.

    Results are cached by ``(u_crash, u_time)``: a table already solved at this size or larger
    is returned (truncated) without recomputation, since cells depend only on smaller states.
    Raises :class:`ChickenInputError` (a ``ValueError``) for size < 3, a penalty or u_time that is
    not finite and > 0.
    """
    penalties = _penalty_pair(u_crash)
    u_time = _check_positive("u_time", u_time)
    key = (*penalties, u_time)
    cached = _solved.get(key)
    if cached is not None and cached.size >= size >= 3:
        _solved.move_to_end(key)
        return _at_size(cached, size)
    solution = solve_table(penalties, size, u_time)
    _remember(key, solution)
    return solution


def _remember(key: tuple[float, float, float], solution: Solution) -> None:
    _solved[key] = solution
    _solved.move_to_end(key)
    while len(_solved) > _CACHE_ENTRIES:
        _solved.popitem(last=False)


def _at_size(solution: Solution, size: int) -> Solution:
    return solution if solution.size == size else solution.truncated(size)


def _penalty_pairs(u_crash: object) -> np.ndarray:
    """K penalties (symmetric games) or K (Y, X) pairs as a (K, 2) array, each finite and > 0."""
    try:
        pairs = np.asarray(u_crash, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ChickenInputError("u_crash must be a sequence of penalties or of (Y, X) pairs of numbers > 0") from None
    if pairs.ndim == 1:
        pairs = np.stack([pairs, pairs], axis=1)
    if pairs.ndim != 2 or pairs.shape[1] != 2:
        raise ChickenInputError(f"u_crash must be a sequence of K penalties or a (K, 2) array of (Y, X) pairs, got shape {pairs.shape}")
    bad = np.flatnonzero(~(np.isfinite(pairs) & (pairs > 0)).all(axis=1))
    if len(bad):
        raise ChickenInputError(f"u_crash[{bad[0]}] must be > 0 and finite, got {pairs[bad[0]].tolist()}")
    return pairs


def solve_many(u_crash: object, size: int = 30, u_time: float = 1.0) -> list[Solution]:
    """Solve K games of one size in one vectorised recursion: ``solve(u_crash[k], size, u_time)``
    for each k, in order.

    ``u_crash``: a sequence of K penalties (symmetric games) or a (K, 2) array of (Y, X) pairs.
    numpy's per-call overhead is paid once per row for all K games instead of K times, which is
    what makes a search over penalties (the fit) or a population of agents each with its own
    penalty cheap. Shares :func:`solve`'s cache: games already solved at this size or larger are
    taken from it, and the newly solved ones are entered (the most recent stay).
    """
    pairs = _penalty_pairs(u_crash)
    u_time = _check_positive("u_time", u_time)
    size = _check_size(size)
    keys = [(py, px, u_time) for py, px in pairs.tolist()]
    unique = list(dict.fromkeys(keys))
    solved = {key: _solved[key] for key in unique if key in _solved and _solved[key].size >= size}
    missing = [key for key in unique if key not in solved]
    if missing:
        solved.update(zip(missing, _solve_stacked(np.array([key[:2] for key in missing]), size, u_time)))
        for key in missing[-_CACHE_ENTRIES:]:  # a copy: a view would keep the whole stack alive
            table = solved[key]
            _remember(key, Solution(table.u_crash, u_time, _frozen(table.yield_prob), _frozen(table.value)))
    return [_at_size(solved[key], size) for key in keys]


def _frozen(array: np.ndarray) -> np.ndarray:
    copy = np.ascontiguousarray(array)
    copy.setflags(write=False)
    return copy
