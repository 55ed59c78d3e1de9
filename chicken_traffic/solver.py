"""Exact solver of Sequential Chicken (Fox et al.; Soni and Fox), vectorised over games.

State ``(y, x)``: boxes left to the conflict point for the row player **Y** and the column
player **X**. Each tick both choose at once SLOW (advance 1 box) or FAST (advance 2 boxes) and
pay ``u_time``. The crash cells (0, 0) and (1, 1) cost each player its crash penalty; a player
who has passed pays nothing more while the other still has its remaining boxes to go at FAST
(``u_time`` per 2 boxes). Everything else is the 2x2 stage game

    payoff(a_Y, a_X) = V(y - a_Y, x - a_X) - u_time,     a in {SLOW = 1 box, FAST = 2 boxes},

valued under one selected Nash equilibrium. Cell ``(y, x)`` depends only on rows ``y - 1`` and
``y - 2``. Only the cells next to the diagonal (``|y - x| <= 1``) are a real game: further out both
players go FAST and each pays its own boxes, which :func:`_solve_band` proves. So a table is
``size`` steps of a few cells, and many games (:func:`solve_many`) share each step.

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

import os
from collections import OrderedDict
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from chicken_traffic.errors import ChickenInputError, shown
from chicken_traffic.settings import checked_number

Y, X = 0, 1
"""Index of each player in the last axis of :attr:`Solution.yield_prob` and :attr:`Solution.value`."""

_CACHE_ENTRIES = 8
STACK_CELLS = 16_384
"""Cells per row of a stack of games solved together (:func:`solve_many`)."""


VALUE_LIMIT = 1e300
"""Largest crash penalty and ``u_time`` accepted. The recursion takes differences of differences of
values as large as the penalty plus ``size * u_time``; below 1e300 they stay finite (floats end at
1.8e308), and the tables match a 700-digit decimal recursion (tests/test_solver.py)."""

DENSE_BYTES = 32
"""Bytes per state of the full tables :attr:`Solution.yield_prob` and :attr:`Solution.value` together
(two (size, size, 2) float arrays); :meth:`Solution.save` writes both."""
BAND_GAME_BYTES, BAND_ROW_BYTES = 232, 64
"""Peak bytes per game and row, and per row, of solving games on the band (measured with tracemalloc:
224 to 227 per game and row for 16 to 200 games, 275 for one)."""

BAND = 1
"""Half-width of the band ``|y - x| <= BAND`` around the diagonal where the game is played; off it
both players go FAST, each paying its own boxes (proved in :func:`_solve_band`)."""


@dataclass(frozen=True)
class Solution:
    """A solved game table.

    ``yield_prob[y, x]`` is ``(P_Y(SLOW), P_X(SLOW))`` at state ``(y, x)``, NaN at terminal cells
    (any ``y < 2`` or ``x < 2``); ``value[y, x]`` is the expected utility pair ``(V_Y, V_X)``,
    terminal cells included. Both arrays are read-only.

    Stored compactly: only the band ``|y - x| <= BAND`` depends on the penalties (``band_prob``,
    ``band_value``, shape (size, 2 BAND + 1, 2), cell ``(y, y - d)`` at ``[y, d + BAND]``; entries
    for columns outside the table are not part of it); every other cell is (FAST, FAST) with :func:`own_boxes_values`. The full
    arrays are built on first use; :meth:`at` and :meth:`diagonal` read the band directly, so a
    population of thousands of tables costs kilobytes each.
    """

    u_crash: tuple[float, float]
    u_time: float
    band_prob: np.ndarray
    band_value: np.ndarray

    @property
    def size(self) -> int:
        return self.band_prob.shape[0]

    @cached_property
    def yield_prob(self) -> np.ndarray:
        require_dense_memory(self.size, tables=1)
        off_band = np.zeros((self.size, self.size, 2))
        off_band[:2], off_band[:, :2] = np.nan, np.nan
        return _with_band(off_band, self.band_prob)

    @cached_property
    def value(self) -> np.ndarray:
        require_dense_memory(self.size, tables=1)
        return _with_band(own_boxes_values(self.size, self.u_time), self.band_value)

    def at(self, y: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(yield_prob[y, x], value[y, x])`` for arrays of states, each of shape ``y.shape + (2,)``,
        without building the full table."""
        y, x = np.broadcast_arrays(np.asarray(y, dtype=np.int64), np.asarray(x, dtype=np.int64))
        if y.size and not (0 <= min(y.min(), x.min()) and max(y.max(), x.max()) < self.size):
            raise IndexError(f"states must be in 0 .. {self.size - 1} of this table")
        d = y - x
        near = np.abs(d) <= BAND
        prob = np.where(((y < 2) | (x < 2))[..., None], np.nan, np.zeros(y.shape + (2,)))
        value = np.stack([-self.u_time * y / 2.0, -self.u_time * x / 2.0], axis=-1)
        prob[near], value[near] = self.band_prob[y[near], d[near] + BAND], self.band_value[y[near], d[near] + BAND]
        return prob, value

    def diagonal(self) -> tuple[np.ndarray, np.ndarray]:
        """``(yield_prob[n, n], value[n, n])`` for n = 0 .. size-1, each of shape (size, 2)."""
        return self.band_prob[:, BAND], self.band_value[:, BAND]

    def truncated(self, size: int) -> Solution:
        """The top-left ``size`` x ``size`` table, which is the solution of that size."""
        return Solution(self.u_crash, self.u_time, self.band_prob[:size], self.band_value[:size])

    def save(self, path: str | Path) -> None:
        """Write the whole table to an ``.npz`` file (keys ``u_crash``, ``u_time``, ``yield_prob``,
        ``value``) that :meth:`load` reads back; see :func:`check_save`."""
        path = check_save(path, self.size)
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
                tables = [np.asarray(data[key], dtype=float) for key in ("yield_prob", "value")]
                u_time = float(data["u_time"])
            size = tables[0].shape[0]
            if tables[0].shape != (size, size, 2) or tables[1].shape != (size, size, 2) or size < 3:
                raise ValueError(f"tables of shape {tables[0].shape} and {tables[1].shape}, not two of (size, size, 2)")
        except (OSError, KeyError, ValueError, IndexError) as exc:  # IndexError: a 0-d table has no shape[0]
            raise ChickenInputError(f"{path}: not a solution table saved by Solution.save ({exc})") from None
        return cls((u_crash[0], u_crash[1]), u_time, *(_band_of(table) for table in tables))


def check_save(path: str | Path, size: int) -> Path:
    """``path`` if a table of ``size`` can be saved there, checked before anything is solved: its name
    ends in ``.npz`` (numpy would append ``.npz`` to any other name, so ``t.txt`` would be written as
    ``t.txt.npz``, and ``np.load`` users look for ``.npz``) and the full tables fit in memory."""
    path = Path(path)
    if path.suffix.lower() != ".npz":
        raise ChickenInputError(f"{path}: a solution table is a numpy .npz archive; the file name must end in .npz")
    require_dense_memory(size, tables=2)
    return path


def available_memory() -> int | None:
    """Bytes the operating system can still give a process (Linux ``MemAvailable``, else the free
    physical pages); None where it does not say."""
    try:
        with open("/proc/meminfo") as handle:
            for line in handle:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):
        return None


def _require_memory(size: int, needed: int, what: str, largest: int) -> None:
    """An error naming ``size``, the bytes ``what`` needs and the largest size that fits, when
    ``needed`` exceeds the memory available."""
    available = available_memory()
    if available is not None and needed > available:
        raise ChickenInputError(
            f"size {size}: {needed / 1e9:.3g} GB for {what}, more than the {available / 1e9:.3g} GB of memory available; "
            f"allowed here: size 3 to {max(largest(available), 3)}")


def require_dense_memory(size: int, tables: int = 2) -> None:
    """Raise :class:`ChickenInputError` if ``tables`` full (size, size, 2) tables do not fit in memory."""
    per_state = DENSE_BYTES // 2 * tables
    _require_memory(size, per_state * size * size, f"the full table{'s' if tables > 1 else ''} ({per_state} bytes per state)",
                    lambda available: int((available / per_state) ** 0.5))


def _band_cells(size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(y, x, j)`` of every band cell inside a ``size`` x ``size`` table, ``x = y - (j - BAND)``."""
    y, j = np.meshgrid(np.arange(size), np.arange(2 * BAND + 1), indexing="ij")
    x = y - (j - BAND)
    inside = (x >= 0) & (x < size)
    return y[inside], x[inside], j[inside]


def _with_band(off_band: np.ndarray, band: np.ndarray) -> np.ndarray:
    y, x, j = _band_cells(len(band))
    off_band[y, x] = band[y, j]
    off_band.setflags(write=False)
    return off_band


def _band_of(table: np.ndarray) -> np.ndarray:
    band = np.full((len(table), 2 * BAND + 1, 2), np.nan)
    y, x, j = _band_cells(len(table))
    band[y, j] = table[y, x]
    band.setflags(write=False)
    return band


def _penalty_pair(u_crash: float | tuple[float, float]) -> tuple[float, float]:
    if isinstance(u_crash, (tuple, list)):
        if len(u_crash) != 2:
            raise ChickenInputError(f"u_crash must be one penalty or a pair (Y, X), got {len(u_crash)} values")
        y, x = (checked_number(f"u_crash[{i}] (player {p})", u_crash[i], 0.0, VALUE_LIMIT) for i, p in enumerate("YX"))
        return y, x
    penalty = checked_number("u_crash", u_crash, 0.0, VALUE_LIMIT)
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
    ``q = y_gain_vs_fast / (y_gain_vs_fast - y_gain_vs_slow)`` (docs/model.md's
    ``(A11 - A01) / (A00 - A01 - A10 + A11)``) and likewise ``p`` from X's gains; it exists when
    each player's two gains have strictly opposite signs.

    Selection, the smallest ``|p - q|`` first in nashpy's order: (SLOW, SLOW) and (FAST, FAST)
    (|p - q| = 0), then the mixed one (0 < |p - q| < 1), then (SLOW, FAST) and (FAST, SLOW).
    """
    slow_slow = (y_gain_vs_slow >= 0) & (x_gain_vs_slow >= 0)
    fast_fast = (y_gain_vs_fast <= 0) & (x_gain_vs_fast <= 0)
    slow_fast = (y_gain_vs_fast >= 0) & (x_gain_vs_slow <= 0)
    # signs compared, not products: a product of two gains of a huge penalty overflows, of tiny ones underflows to 0
    mixed = (np.sign(y_gain_vs_slow) * np.sign(y_gain_vs_fast) < 0) & (np.sign(x_gain_vs_slow) * np.sign(x_gain_vs_fast) < 0)
    with np.errstate(divide="ignore", invalid="ignore"):  # candidates of games with no mixed equilibrium are discarded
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


NEAR_FAST_FAST = 1e-9
"""A stage game whose gains from SLOW against FAST are both smaller than this fraction of the losses
from SLOW against SLOW is within rounding of (FAST, FAST): see :func:`_near_fast_fast`."""


def _near_fast_fast(y_gain_vs_slow: np.ndarray, y_gain_vs_fast: np.ndarray, x_gain_vs_slow: np.ndarray,
                    x_gain_vs_fast: np.ndarray) -> np.ndarray:
    """Games where each player loses by SLOW against SLOW and gains next to nothing by SLOW against FAST:
    ``|gain_vs_fast| < NEAR_FAST_FAST * -gain_vs_slow`` for both.

    Far from the conflict (100 boxes and more) the exact gains against FAST are positive and tiny, the
    game a Chicken game whose mixed equilibrium yields with probability 1e-13 and less. The values there
    are about ``u_time * boxes / 2``, so their differences are rounded to ulps of that size (7e-15 at
    50): a gain can come out 0 or negative, the strict test of :func:`select_equilibrium` then finds no
    mixed equilibrium and took a pure (SLOW, FAST), P(SLOW) = 1. The mixed formula, clipped to [0, 1],
    is the same equilibrium where the signs are right and its limit where rounding flipped them. The
    losses against SLOW are about ``u_time / 2``, so the bound stays above the rounding up to millions
    of boxes. Degenerate games at special penalties (exact ties near the crash cells) are not near:
    one gain against FAST is 0 there, the other of the size of ``u_time``."""
    return (np.abs(y_gain_vs_fast) < NEAR_FAST_FAST * -y_gain_vs_slow) & (np.abs(x_gain_vs_fast) < NEAR_FAST_FAST * -x_gain_vs_slow)


def play_stage(
    a00: np.ndarray, a01: np.ndarray, a10: np.ndarray, a11: np.ndarray,
    b00: np.ndarray, b01: np.ndarray, b10: np.ndarray, b11: np.ndarray, u_time: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(p, q, V_Y, V_X)`` of many stage games, the entries ``a`` (Y's) and ``b`` (X's) values of the
    successor states, ``[a_Y][a_X]`` with index 0 = SLOW: the equilibrium of
    :func:`select_equilibrium` and its expected payoffs ``[p, 1-p] @ M @ [q, 1-q] - u_time``. The
    ``-u_time`` every entry carries moves no equilibrium, so it is paid once at the end.

    The payoffs are the four entries weighted by their probabilities, so a pure profile takes its entry
    exactly: a form expanded around one entry, ``a11 + p (a01 - a11) + ...``, cancels a crash
    entry's penalty against itself and loses the time costs beside a large penalty (at 1e300 a value
    of -1.5 came out -1.0).

    Far from the conflict the game is within rounding of (FAST, FAST) (:func:`_near_fast_fast`): there
    the mixed equilibrium's own formula is kept, clipped to [0, 1], whatever the signs rounding left."""
    gains = (a00 - a10, a01 - a11, b00 - b01, b10 - b11)
    p, q = select_equilibrium(*gains)
    near = _near_fast_fast(*gains)
    if near.any():
        y_slow, y_fast, x_slow, x_fast = gains
        with np.errstate(divide="ignore", invalid="ignore"):  # near: both gains vs SLOW are < 0
            np.copyto(p, np.clip(x_fast / (x_fast - x_slow), 0.0, 1.0), where=near)
            np.copyto(q, np.clip(y_fast / (y_fast - y_slow), 0.0, 1.0), where=near)
    weights = (p * q, p * (1 - q), (1 - p) * q, (1 - p) * (1 - q))
    value_y = sum(w * a for w, a in zip(weights, (a00, a01, a10, a11))) - u_time
    value_x = sum(w * b for w, b in zip(weights, (b00, b01, b10, b11))) - u_time
    return p, q, value_y, value_x


def _check_size(size: int) -> int:
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 3:
        raise ChickenInputError(f"size must be an integer >= 3, got {shown(size)}")
    return int(size)


def require_band_memory(size: int, games: int = 1) -> None:
    """Raise :class:`ChickenInputError` if solving ``games`` games of ``size`` does not fit in memory."""
    per_row = BAND_GAME_BYTES * games + BAND_ROW_BYTES
    _require_memory(size, size * per_row, f"solving {games} game{'s' if games > 1 else ''} ({per_row} bytes per row)",
                    lambda available: int(available // per_row))


def own_boxes_values(size: int, u_time: float) -> np.ndarray:
    """``(-u_time * y / 2, -u_time * x / 2)`` at every state: each player pays only its own boxes
    at FAST. This is the value of every non-crash terminal cell and, away from the diagonal, of
    every cell (see :func:`_solve_band`)."""
    own = -u_time * np.arange(size) / 2.0
    return np.stack(np.broadcast_arrays(own[:, None], own[None, :]), axis=-1)


def _solve_stacked(penalties: np.ndarray, size: int, u_time: float) -> list[Solution]:
    """Solve K games, ``penalties`` a (K, 2) array of (Y, X) crash penalties, in stacks of about
    :data:`STACK_CELLS` band cells a row: enough games per numpy call to pay its overhead once for
    many, few enough that a row of the stack stays in the processor's cache."""
    require_band_memory(size, len(penalties))
    games = max(1, STACK_CELLS // (2 * BAND + 3))
    return [table for start in range(0, len(penalties), games) for table in _solve_band(penalties[start:start + games], size, u_time)]


def _solve_band(penalties: np.ndarray, size: int, u_time: float) -> list[Solution]:
    """The stage-game recursion of K games on the band ``|d| <= BAND``, ``d = y - x``; every other
    cell is (FAST, FAST) with :func:`own_boxes_values`, so the work per game grows with ``size``,
    not ``size**2``.

    Why every cell with ``|d| >= 2`` is (FAST, FAST), by induction on y, with t = u_time:
    - ``|d| >= 3``: the four successors (y-1, x-1), (y-1, x-2), (y-2, x-1), (y-2, x-2) have
      ``|d| >= 2``, so own-boxes values; each player's gain from SLOW over FAST is ``-t/2``
      whatever the other does: (FAST, FAST) is the only equilibrium, and its value
      ``V(y-2, x-2) - t`` is own-boxes again.
    - ``d = 2`` (``d = -2`` mirrored): Y's gains are ``-t/2`` again, and X's gain against FAST is
      ``V_X(x, x-1) + t (x-2)/2``. From the band cell (x, x-1) X pays at least ``t`` per 2 of its
      ``x-1`` boxes and, if it crashes, the penalty ``> 0`` on top of at least ``t (x-2)/2``, so
      ``V_X(x, x-1) < -t (x-2)/2``: FAST is X's strict best reply to FAST, SLOW is not Y's best
      reply to SLOW, and the selection (SLOW, SLOW first, then (FAST, FAST)) takes (FAST, FAST).
    The full-table recursion, :func:`chicken_traffic.reference.rows_solve`, checks this in tests.
    """
    count = len(penalties)
    offsets = np.arange(-BAND - 1, BAND + 2)  # d = y - x; the outer two, own-boxes, only feed the band
    rows = np.arange(size)
    xs = rows[:, None] - offsets
    # (player, y, game, band): a row of every game's band is one contiguous block
    band = np.empty((2, size, count, len(offsets)))
    band[Y] = (-u_time * rows / 2.0)[:, None, None]
    band[X] = (-u_time * xs / 2.0)[:, None, :]
    centre = BAND + 1
    band[:, 0, :, centre] = band[:, 1, :, centre] = -penalties.T  # the crash cells
    probs = np.full((2, size, count, 2 * BAND + 1), np.nan)
    value_y, value_x = band
    for y in range(2, size):
        # band index j holds d = j - centre; cells with x = y - d < 2 are terminal and kept
        last = min(2 * BAND + 1, y + BAND - 1)
        # successors: (y-1, x-1) same d, (y-1, x-2) d+1, (y-2, x-1) d-1, (y-2, x-2) same d
        a00, a01, a10, a11 = value_y[y - 1, :, 1:last + 1], value_y[y - 1, :, 2:last + 2], value_y[y - 2, :, :last], value_y[y - 2, :, 1:last + 1]
        b00, b01, b10, b11 = value_x[y - 1, :, 1:last + 1], value_x[y - 1, :, 2:last + 2], value_x[y - 2, :, :last], value_x[y - 2, :, 1:last + 1]
        probs[Y, y, :, :last], probs[X, y, :, :last], value_y[y, :, 1:last + 1], value_x[y, :, 1:last + 1] = play_stage(
            a00, a01, a10, a11, b00, b01, b10, b11, u_time)
    # (game, y, band, player) blocks, a contiguous band per game; cells beyond the table NaN
    outside = (xs[:, 1:-1] < 0) | (xs[:, 1:-1] >= size)
    blocks = []
    for array in (probs, band[..., 1:-1]):
        block = np.ascontiguousarray(array.transpose(2, 1, 3, 0))
        block[:, outside] = np.nan
        block.setflags(write=False)
        blocks.append(block)
    band_prob, band_value = blocks
    return [Solution((float(py), float(px)), u_time, band_prob[k], band_value[k]) for k, (py, px) in enumerate(penalties.tolist())]


def solve_table(u_crash: float | tuple[float, float] = 100.0, size: int = 30, u_time: float = 1.0) -> Solution:
    """Solve the game without the cache; see :func:`solve`."""
    penalties = _penalty_pair(u_crash)
    u_time = checked_number("u_time", u_time, 0.0, VALUE_LIMIT)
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
    Raises :class:`ChickenInputError` (a ``ValueError``) for size < 3 or a solve larger than the
    memory available, and for a penalty or u_time outside (0, :data:`VALUE_LIMIT`].
    """
    penalties = _penalty_pair(u_crash)
    u_time = checked_number("u_time", u_time, 0.0, VALUE_LIMIT)
    size = _check_size(size)  # before the cache: a size of 3.5 would slice a cached table
    key = (*penalties, u_time)
    cached = _solved.get(key)
    if cached is not None and cached.size >= size:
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
    """K penalties (symmetric games) or K (Y, X) pairs as a (K, 2) array, each in (0, VALUE_LIMIT]."""
    try:
        pairs = np.asarray(u_crash, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ChickenInputError(f"u_crash must be a sequence of penalties or of (Y, X) pairs, each a number in (0, {VALUE_LIMIT:g}], "
                                f"got {shown(u_crash)}") from None
    if pairs.ndim == 1:
        pairs = np.stack([pairs, pairs], axis=1)
    if pairs.ndim != 2 or pairs.shape[1] != 2:
        raise ChickenInputError(f"u_crash must be a sequence of K penalties or a (K, 2) array of (Y, X) pairs, got shape {pairs.shape}")
    bad = np.flatnonzero(~((pairs > 0) & (pairs <= VALUE_LIMIT)).all(axis=1))
    if len(bad):
        raise ChickenInputError(f"u_crash[{bad[0]}] must be in (0, {VALUE_LIMIT:g}], got {pairs[bad[0]].tolist()}")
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
    u_time = checked_number("u_time", u_time, 0.0, VALUE_LIMIT)
    size = _check_size(size)
    keys = [(py, px, u_time) for py, px in pairs.tolist()]
    unique = list(dict.fromkeys(keys))
    solved = {key: _solved[key] for key in unique if key in _solved and _solved[key].size >= size}
    missing = [key for key in unique if key not in solved]
    if missing:
        solved.update(zip(missing, _solve_stacked(np.array([key[:2] for key in missing]), size, u_time)))
        for key in missing[-_CACHE_ENTRIES:]:  # a copy: a view would keep the whole stack alive
            table = solved[key]
            _remember(key, Solution(table.u_crash, u_time, _frozen(table.band_prob), _frozen(table.band_value)))
    return [_at_size(solved[key], size) for key in keys]


def _frozen(array: np.ndarray) -> np.ndarray:
    copy = array.copy()  # np.ascontiguousarray returned the (contiguous) view itself, keeping the stack alive
    copy.setflags(write=False)
    return copy
