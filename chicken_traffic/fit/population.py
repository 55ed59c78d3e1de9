"""The population behind the behaviour: a hierarchical fit of per-subject crash penalties.

Model: subject i has its own penalty, ``log U_i ~ Normal(log median, sigma)``; each of its decisions
at diagonal state n is SLOW with the symmetric game's yield probability ``p(U_i, n)``. A subject's
marginal likelihood integrates its own penalty out,

    L_i(median, sigma) = sum_j w_j(median, sigma) * prod_t p(u_j, n_t)^slow_t (1 - p(u_j, n_t))^(1 - slow_t),

by quadrature over a log-spaced grid ``u_j`` (weights ``w_j``: the normal density of ``log u_j``,
normalised over the grid), with every grid game solved in one :func:`chicken_traffic.solve_many`
call. ``sum_i log L_i`` is maximised over (median, sigma) on a grid, with profile-likelihood 95%
intervals for both (``max - 3.84 / 2``). ``sigma = 0`` is the single-penalty model; the likelihood
ratio against it is compared with 2.71, the 95% point of the half-and-half mixture of chi-square
with 0 and 1 degree of freedom that a variance on its boundary gives.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from chicken_traffic.curves import diagonal_yield_probs
from chicken_traffic.errors import ChickenInputError
from chicken_traffic.fit.likelihood import CHI2_1DOF_95, PROBABILITY_FLOOR

QUADRATURE_POINTS = 241
MEDIAN_POINTS = 561
SIGMAS = np.concatenate([[0.0], np.geomspace(0.01, 4.0, 241)])
"""The sigma grid (natural log): 0, the single-penalty model, then log-spaced."""
BOUNDARY_LR_95 = 2.705543454095404
"""95% point of 0.5 chi2(0) + 0.5 chi2(1): a variance tested at zero."""
MAX_STATE = 2_000
"""The largest state fitted: ``QUADRATURE_POINTS`` tables of this size are solved."""


@dataclass(frozen=True)
class PopulationFit:
    """The fitted population: median and sigma with their profile intervals, and the subjects."""

    median_s: float
    median_ci95: tuple[float | None, float | None]
    sigma: float
    sigma_ci95: tuple[float | None, float | None]
    log_likelihood: float
    single_log_likelihood: float
    subjects: np.ndarray
    posterior_mean_s: np.ndarray
    """Each subject's posterior mean penalty at the fitted population."""
    status: str

    @property
    def likelihood_ratio_vs_single(self) -> float:
        return 2 * (self.log_likelihood - self.single_log_likelihood)

    def report(self) -> dict[str, Any]:
        """``report.json``'s ``population`` entry (open interval ends are null)."""
        return {"median_s": self.median_s, "median_ci95": list(self.median_ci95), "sigma": self.sigma,
                "sigma_ci95": list(self.sigma_ci95), "status": self.status,
                "likelihood_ratio_vs_single": self.likelihood_ratio_vs_single, "spread_threshold": BOUNDARY_LR_95,
                "log_likelihood": self.log_likelihood, "subjects": len(self.subjects)}


def subject_log_likelihoods(subject: np.ndarray, boxes: np.ndarray, slow: np.ndarray, log_u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(subjects, L) with ``L[i, j]`` the log-likelihood of subject i's decisions at penalty
    ``exp(log_u[j])``: ``sum_n slow_in log p_j(n) + fast_in log(1 - p_j(n))``."""
    subjects, row = np.unique(subject, return_inverse=True)
    states, column = np.unique(boxes, return_inverse=True)
    slow_counts = np.zeros((len(subjects), len(states)))
    fast_counts = np.zeros_like(slow_counts)
    np.add.at(slow_counts, (row, column), slow)
    np.add.at(fast_counts, (row, column), ~slow)
    p = np.clip(diagonal_yield_probs(np.exp(log_u), states), PROBABILITY_FLOOR, 1 - PROBABILITY_FLOOR)  # (J, states)
    return subjects, slow_counts @ np.log(p).T + fast_counts @ np.log1p(-p).T


def _weights(log_u: np.ndarray, mu: np.ndarray, sigma: float) -> np.ndarray:
    """(M, J): the normal density of ``log_u`` around each centre ``mu``, normalised over the grid;
    at sigma 0 all weight on the grid point nearest ``mu``."""
    if sigma == 0:
        weights = np.zeros((len(mu), len(log_u)))
        weights[np.arange(len(mu)), np.abs(log_u[None, :] - mu[:, None]).argmin(axis=1)] = 1.0
        return weights
    # every centre lies on the grid's span, so the largest term is at most half a step away: no underflow
    weights = np.exp(-0.5 * ((log_u[None, :] - mu[:, None]) / sigma) ** 2)
    return weights / weights.sum(axis=1, keepdims=True)


def _marginal(per_subject: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """(M,): ``sum_i log sum_j w[m, j] exp(L[i, j])``, as one matrix product of each subject's
    likelihoods scaled by its largest (so that they do not underflow) with the weights."""
    top = per_subject.max(axis=1, keepdims=True)
    mixed = np.exp(per_subject - top) @ weights.T  # (I, M)
    return (np.log(np.maximum(mixed, np.finfo(float).tiny)) + top).sum(axis=0)


def _interval(grid: np.ndarray, profile: np.ndarray, best: float, floor_open: bool = True) -> tuple[float | None, float | None]:
    """The connected stretch of ``grid`` around the maximum where ``profile >= max - 3.84 / 2``; an
    end that reaches the grid's is open (None)."""
    threshold = best - CHI2_1DOF_95 / 2
    top = int(np.argmax(profile))
    low = high = top
    while low > 0 and profile[low - 1] >= threshold:
        low -= 1
    while high < len(grid) - 1 and profile[high + 1] >= threshold:
        high += 1
    return (None if low == 0 and floor_open else float(grid[low]), None if high == len(grid) - 1 else float(grid[high]))


def check_states(boxes: np.ndarray) -> None:
    """States the population fit can take: 2 to :data:`MAX_STATE` boxes."""
    boxes = np.asarray(boxes, dtype=np.int64)
    if len(boxes) and boxes.min() < 2:
        raise ChickenInputError(f"states must be n >= 2 boxes, got {boxes.min()}")
    if len(boxes) and boxes.max() > MAX_STATE:
        raise ChickenInputError(f"the population fit solves {QUADRATURE_POINTS} games up to the largest state; states must be "
                                f"<= {MAX_STATE} boxes, got {boxes.max()} (use a coarser box)")


def fit_population(subject: np.ndarray, boxes: np.ndarray, slow: np.ndarray, u_bounds: tuple[float, float] = (0.6, 1e6)) -> PopulationFit:
    """Fit (median, sigma) of the subjects' penalties to their decisions (``boxes`` n >= 2, ``slow``).

    The median is searched over ``u_bounds`` (whose log range is also the quadrature's), sigma over
    :data:`SIGMAS`. ``status``: ``fitted`` (a spread the data show: the ratio against one shared
    penalty passes :data:`BOUNDARY_LR_95`), ``sigma-not-identified`` (they do not: as well explained
    by everybody sharing one penalty, or spread without bound), ``no-subjects`` (fewer than two).
    """
    subject, boxes, slow = np.asarray(subject), np.asarray(boxes, dtype=np.int64), np.asarray(slow, dtype=bool)
    if not (subject.shape == boxes.shape == slow.shape) or boxes.ndim != 1 or len(boxes) == 0:
        raise ChickenInputError("the population fit needs one subject, state and action per observation, and at least one")
    check_states(boxes)
    low, high = (math.log(b) for b in u_bounds)
    log_u = np.linspace(low, high, QUADRATURE_POINTS)
    subjects, per_subject = subject_log_likelihoods(subject, boxes, slow, log_u)
    mu = np.linspace(low, high, MEDIAN_POINTS)
    surface = np.array([_marginal(per_subject, _weights(log_u, mu, sigma)) for sigma in SIGMAS])  # (S, M)
    s_best, m_best = np.unravel_index(int(np.argmax(surface)), surface.shape)
    best = float(surface[s_best, m_best])
    single = float(surface[0].max())
    sigma_profile, median_profile = surface.max(axis=1), surface.max(axis=0)
    sigma_ci = _interval(SIGMAS, sigma_profile, best, floor_open=False)
    median_ci = tuple(None if end is None else math.exp(end) for end in _interval(mu, median_profile, best))
    weights = _weights(log_u, mu[m_best:m_best + 1], float(SIGMAS[s_best]))[0]
    posterior = weights[None, :] * np.exp(per_subject - per_subject.max(axis=1, keepdims=True))
    posterior_mean = (posterior @ np.exp(log_u)) / posterior.sum(axis=1)
    if len(subjects) < 2:
        status = "no-subjects"
    elif 2 * (best - single) >= BOUNDARY_LR_95 and sigma_ci[1] is not None:
        status = "fitted"
    else:
        status = "sigma-not-identified"
    return PopulationFit(math.exp(mu[m_best]), median_ci, float(SIGMAS[s_best]), sigma_ci, best, single, subjects,
                         posterior_mean, status)


def plot_population(result: PopulationFit, out_dir: Path) -> list[Path]:
    """The fitted population's density of penalties (log axis) with each subject's posterior mean
    penalty marked beneath it, PNG + SVG (``population``)."""
    from chicken_traffic.plotting import pyplot, save_figure

    plt = pyplot()
    figure, axes = plt.subplots(figsize=(6.4, 4.0))
    low = math.log(max(min(result.posterior_mean_s.min(), result.median_s) / 20, 1e-3))
    high = math.log(max(result.posterior_mean_s.max(), result.median_s) * 20)
    u = np.exp(np.linspace(low, high, 400))
    if result.sigma > 0:
        density = np.exp(-0.5 * ((np.log(u) - math.log(result.median_s)) / result.sigma) ** 2) / (result.sigma * math.sqrt(2 * math.pi))
        axes.plot(u, density, color="tab:red", label=f"population: median {result.median_s:.3g} s, sigma {result.sigma:.2g}")
    else:
        axes.axvline(result.median_s, color="tab:red", label=f"one shared penalty: {result.median_s:.3g} s")
    axes.plot(result.posterior_mean_s, np.zeros(len(result.posterior_mean_s)), "|", color="black", markersize=18,
              label="subjects' posterior mean penalties")
    axes.set_xscale("log")
    axes.set_xlabel("crash penalty $U_{crash}$ (s)")
    axes.set_ylabel("density of log $U_{crash}$")
    axes.set_title(f"Penalties across {len(result.subjects)} subjects ({result.status})")
    axes.legend(loc="upper left", fontsize=8)
    return save_figure(figure, out_dir / "population")

