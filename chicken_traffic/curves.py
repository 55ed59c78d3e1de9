"""The model's predictions as curves over distance: the lines of the paper's Fig. 7 and Fig. 8.

Distances are the pedestrian's: box n is ``n * pedestrian_box`` metres from the conflict point,
and the game is read on the diagonal state (n, n) as in the paper's fit.
"""

from __future__ import annotations

import numpy as np

from collections.abc import Sequence

from chicken_traffic.solver import Y, solve, solve_many


def diagonal_yield_prob(u_crash: float, boxes: np.ndarray, vehicle_u_crash: float | None = None, u_time: float = 1.0) -> np.ndarray:
    """The pedestrian's P(SLOW) at the diagonal states ``(n, n)`` for each n in ``boxes`` (n >= 2).

    The pedestrian is player Y with penalty ``u_crash``; the vehicle (X) has ``vehicle_u_crash``,
    the same when None, as the paper's fit assumes.
    """
    boxes = np.asarray(boxes, dtype=np.int64)
    penalties = (u_crash, u_crash if vehicle_u_crash is None else vehicle_u_crash)
    return solve(penalties, size=max(3, int(boxes.max()) + 1), u_time=u_time).diagonal()[0][boxes, Y]


def diagonal_yield_probs(u_crash: Sequence[float], boxes: np.ndarray) -> np.ndarray:
    """:func:`diagonal_yield_prob` of each of K symmetric games at once (``u_time = 1``), their games
    solved together (:func:`chicken_traffic.solve_many`): shape (K, len(boxes))."""
    boxes = np.asarray(boxes, dtype=np.int64)
    tables = solve_many(u_crash, max(3, int(boxes.max()) + 1))
    return np.array([table.diagonal()[0][boxes, Y] for table in tables]).reshape(len(tables), len(boxes))


def reach_without_yield(yield_prob: np.ndarray) -> np.ndarray:
    """Probability of reaching each box without having yielded, boxes ordered far to near.

    ``reach[i] = prod_{k < i} (1 - yield_prob[k])``: every decision further away was FAST
    (and the vehicle did not yield either, so the game went on). ``reach[0] = 1``.
    """
    return np.concatenate([[1.0], np.cumprod(1.0 - np.asarray(yield_prob, dtype=float))[:-1]])


def model_curves(u_crash: float, max_distance: float = 4.0, pedestrian_box: float = 0.2, vehicle_u_crash: float | None = None) -> dict[str, np.ndarray]:
    """Fig. 7 and Fig. 8 model lines for one penalty, ordered from ``max_distance`` to box 2.

    Keys: ``boxes``, ``distance_m``, ``yield_prob`` (Fig. 7), ``reach_without_yield`` (Fig. 8).
    """
    far = max(2, int(np.floor(max_distance / pedestrian_box + 1e-9)))
    boxes = np.arange(far, 1, -1)
    yield_prob = diagonal_yield_prob(u_crash, boxes, vehicle_u_crash)
    return {
        "boxes": boxes,
        "distance_m": boxes * pedestrian_box,
        "yield_prob": yield_prob,
        "reach_without_yield": reach_without_yield(yield_prob),
    }
