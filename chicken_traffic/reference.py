"""Second methods to check :func:`chicken_traffic.solve` against and to benchmark it.

:func:`reference_solve`: nashpy support enumeration on every cell, as the pod's node ran it; slow
(seconds for a 30 x 30 table), needs the ``[dev]`` extra (nashpy). :func:`rows_solve`: every cell
a stage game, vectorised over rows; numpy only.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from chicken_traffic.solver import X, Y, _penalty_pair, play_stage, terminal_values


@dataclass(frozen=True)
class Table:
    """A game table computed cell by cell: :class:`chicken_traffic.Solution`'s arrays, all of them
    stored, so that the band the solver keeps and the cells it derives are both checked."""

    u_crash: tuple[float, float]
    u_time: float
    yield_prob: np.ndarray
    value: np.ndarray


def reference_solve(u_crash: float | tuple[float, float], size: int, u_time: float = 1.0) -> Table:
    """Solve cell by cell, anti-diagonal by anti-diagonal, with nashpy's support enumeration.

    Selection as the reference: the equilibrium with the smallest ``|p_Y - p_X|`` (equal
    probabilities for equal penalties), the first one nashpy yields on ties.
    """
    import nashpy

    penalties = _penalty_pair(u_crash)
    value = terminal_values(size, penalties, u_time)
    yield_prob = np.full((size, size, 2), np.nan)
    for total in range(4, 2 * size - 1):
        for y in range(max(2, total - size + 1), min(size, total - 1)):
            x = total - y
            after = np.array([[value[y - a_y, x - a_x] for a_x in (1, 2)] for a_y in (1, 2)])
            A, B = after[..., Y] - u_time, after[..., X] - u_time
            with warnings.catch_warnings():  # nashpy warns about degenerate games it still solves
                warnings.simplefilter("ignore")
                equilibria = list(nashpy.Game(A, B).support_enumeration())
            row, col = min(equilibria, key=lambda eq: abs(eq[0][0] - eq[1][0]))
            yield_prob[y, x] = (row[0], col[0])
            value[y, x] = (row @ A @ col, row @ B @ col)
    return Table(penalties, u_time, yield_prob, value)


def rows_solve(penalties: np.ndarray, size: int, u_time: float = 1.0) -> list[Table]:
    """K games, ``penalties`` a (K, 2) array of (Y, X) crash penalties, with every cell of every
    row a stage game: the recursion :func:`chicken_traffic.solve` ran before it solved only the
    band near the diagonal. Vectorised, so a second method fast enough to check the band's claim
    over thousands of penalties that nashpy could not reach."""
    count = len(penalties)
    # (player, y, game, x): one row of every game is one contiguous block, so each step below is a
    # few numpy calls over K x size cells
    base = np.moveaxis(terminal_values(size, (0.0, 0.0), u_time), -1, 0)
    planes = np.repeat(base[:, :, None], count, axis=2)
    for cell in (0, 1):  # the crash cells are the only terminal values that depend on the penalties
        planes[:, cell, :, cell] = -penalties.T
    probs = np.full((2, size, count, size), np.nan)
    value_y, value_x = planes
    for y in range(2, size):
        # stage game at (y, x), x = 2 .. size-1: slices [1:-1] are column x - 1, [:-2] column x - 2
        a00, a01, a10, a11 = value_y[y - 1, :, 1:-1], value_y[y - 1, :, :-2], value_y[y - 2, :, 1:-1], value_y[y - 2, :, :-2]
        b00, b01, b10, b11 = value_x[y - 1, :, 1:-1], value_x[y - 1, :, :-2], value_x[y - 2, :, 1:-1], value_x[y - 2, :, :-2]
        probs[Y, y, :, 2:], probs[X, y, :, 2:], value_y[y, :, 2:], value_x[y, :, 2:] = play_stage(
            a00, a01, a10, a11, b00, b01, b10, b11, u_time)
    # (game, y, x, player) views
    yield_prob, value = probs.transpose(2, 1, 3, 0), planes.transpose(2, 1, 3, 0)
    yield_prob.setflags(write=False)
    value.setflags(write=False)
    return [Table((float(py), float(px)), u_time, yield_prob[k], value[k]) for k, (py, px) in enumerate(penalties.tolist())]
