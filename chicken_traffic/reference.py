"""The reference algorithm: nashpy support enumeration on every cell, as the pod's node ran it.

Slow (seconds for a 30 x 30 table) and kept only to check :func:`chicken_traffic.solve`
against and to benchmark it. Needs the ``[dev]`` extra (nashpy).
"""

from __future__ import annotations

import warnings

import numpy as np

from chicken_traffic.solver import X, Y, Solution, _penalty_pair, terminal_values


def reference_solve(u_crash: float | tuple[float, float], size: int, u_time: float = 1.0) -> Solution:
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
    return Solution(penalties, u_time, yield_prob, value)
