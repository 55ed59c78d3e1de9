"""The fit's outputs: the empirical yield table, report.json and Fig. 7 / Fig. 8."""

from __future__ import annotations

import csv
import json
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from chicken_traffic.curves import diagonal_yield_prob, reach_without_yield
from chicken_traffic.fit.likelihood import CHI2_1DOF_95, FitResult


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
    """``data`` as JSON; numpy scalars and arrays anywhere in it are written as their Python values."""
    path.write_text(json.dumps(data, indent=2, allow_nan=False, default=json_value) + "\n")


def json_value(value: Any) -> Any:
    """What ``json`` cannot write itself: a numpy scalar (np.bool_ is no bool) or array, as Python values."""
    if isinstance(value, (np.generic, np.ndarray)):
        return value.tolist()
    raise TypeError(f"Object of type {type(value).__name__} is not JSON serializable")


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
