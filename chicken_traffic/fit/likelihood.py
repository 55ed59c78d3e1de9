"""Maximum-likelihood fit of one crash penalty shared by every pedestrian, with its interval and the no-signal test."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from chicken_traffic.controller import MAX_BOXES_LIMIT
from chicken_traffic.curves import diagonal_yield_probs
from chicken_traffic.errors import ChickenInputError
from chicken_traffic.fit.filtering import filter_observations, fitted_state
from chicken_traffic.fit.observations import Observations
from chicken_traffic.fit.settings import _settings

CHI2_1DOF_95 = 3.841458820694124
"""95% quantile of chi-square with 1 degree of freedom: the interval is LL >= LL_max - 3.84 / 2."""
PROBABILITY_FLOOR = 1e-12
"""Keeps log(p) finite where the model gives p = 0 (small penalties, odd boxes)."""
GRID_BLOCK = 16
"""Penalties of the likelihood grid solved in one :func:`solve_many` call."""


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
    return float(log_likelihoods([u_crash], counts)[0])


def log_likelihoods(u_crash: Sequence[float], counts: BoxCounts) -> np.ndarray:
    """:func:`log_likelihood` of each penalty, their games solved together (:func:`solve_many`):
    ``sum_n slow_n log p_n(U) + (total_n - slow_n) log(1 - p_n(U))`` with ``p_n`` the yield
    probability at the diagonal state (n, n)."""
    p = np.clip(diagonal_yield_probs(u_crash, counts.boxes), PROBABILITY_FLOOR, 1 - PROBABILITY_FLOOR)
    return np.sum(counts.slow * np.log(p) + (counts.total - counts.slow) * np.log1p(-p), axis=1)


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
    progress: Callable[[Sequence[np.ndarray]], Iterable[np.ndarray]] | None = None,
) -> FitResult:
    """Maximum likelihood of the pedestrians' penalty from states n (>= 2) and SLOW flags.

    A log-spaced grid over ``u_bounds`` (solved in blocks of :data:`GRID_BLOCK` penalties, which
    ``progress`` may wrap) finds the best region, golden-section search refines it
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
    if boxes.max() > MAX_BOXES_LIMIT:
        raise ChickenInputError(f"states must be n <= {MAX_BOXES_LIMIT} boxes, the decision module's horizon (max_boxes), "
                                f"got {boxes.max()} on {int(np.sum(boxes > MAX_BOXES_LIMIT))} row(s)")
    counts = BoxCounts.of(boxes, slow)

    def ll(log_u: float) -> float:
        return log_likelihood(math.exp(log_u), counts)

    low, high = (math.log(b) for b in settings["u_bounds"])
    grid = np.linspace(low, high, grid_points)
    blocks = np.array_split(grid, math.ceil(grid_points / GRID_BLOCK))
    values = np.concatenate([log_likelihoods(np.exp(block), counts) for block in (progress(blocks) if progress else blocks)])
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




def fit_observations(observations: Observations, config: Mapping[str, Any] | None = None,
                     progress: Callable[[Sequence[np.ndarray]], Iterable[np.ndarray]] | None = None) -> tuple[FitResult, dict[str, int]]:
    """Filter and fit: the whole of the paper's analysis on read observations."""
    kept, counts = filter_observations(observations, config)
    return fit_filtered(kept, counts, config, progress), counts


def fit_filtered(kept: Observations, counts: Mapping[str, int], config: Mapping[str, Any] | None = None,
                 progress: Callable[[Sequence[np.ndarray]], Iterable[np.ndarray]] | None = None) -> FitResult:
    """Fit the observations :func:`filter_observations` kept; ``counts`` name the filters when none are left."""
    settings = _settings(config)
    if not len(kept):
        raise ChickenInputError(f"no observations left to fit after filtering ({', '.join(f'{k}: {v}' for k, v in counts.items())})")
    return fit_u_crash(fitted_state(kept, settings["state"]), kept.slow, settings, progress=progress)
