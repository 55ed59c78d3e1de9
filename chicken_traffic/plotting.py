"""Figures (matplotlib, headless), written as PNG and SVG side by side. Needs the ``[plot]`` extra."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np


def pyplot():
    """matplotlib.pyplot on the headless Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(figure, out_stem: Path) -> list[Path]:
    """Write ``out_stem.png`` and ``out_stem.svg``; returns both paths."""
    written = []
    for suffix in (".png", ".svg"):
        path = out_stem.with_suffix(suffix)
        figure.savefig(path, dpi=150, bbox_inches="tight")
        written.append(path)
    pyplot().close(figure)
    return written


def plot_model_curves(curves: Mapping[float, Mapping[str, np.ndarray]], out_dir: Path) -> list[Path]:
    """The model lines of Fig. 7 (yield probability by distance) and Fig. 8 (reach without yield)."""
    plt = pyplot()
    written = []
    for key, ylabel, title, stem in (
        ("yield_prob", "P(pedestrian yields)", "Model yield probability (Fig. 7 model lines)", "yield_probability"),
        ("reach_without_yield", "P(reached without yielding)", "Reaching each distance without yielding (Fig. 8)", "reach_without_yield"),
    ):
        figure, axes = plt.subplots(figsize=(6.4, 4.0))
        for u_crash, curve in curves.items():
            axes.plot(curve["distance_m"], curve[key], marker=".", label=f"$U_{{crash}}$ = {u_crash:g} s")
        style_distance_axes(axes, ylabel, title)
        written += save_figure(figure, out_dir / stem)
    return written


def style_distance_axes(axes, ylabel: str, title: str) -> None:
    """A probability against the pedestrian's distance, the conflict point on the right (as the
    paper); the legend beside the axes, where it hides no curve."""
    axes.set_xlabel("pedestrian distance to conflict point (m)")
    axes.set_ylabel(ylabel)
    axes.set_ylim(-0.02, 1.02)
    axes.invert_xaxis()
    axes.set_title(title)
    axes.grid(alpha=0.3)
    axes.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0)


def readable_log_axis(axis) -> None:
    """Log-scale ticks labelled 1, 2, 5, 10, 20, 50, ... in plain numbers, minor ticks unlabelled:
    matplotlib's default labels minor ticks too on a short range, where they run into each other."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(FuncFormatter(lambda value, _: f"{value:g}"))
    axis.set_minor_formatter(NullFormatter())


def outside_legend(figure, handles: list, labels: list[str], title: str | None = None) -> None:
    """One legend for the whole figure, to the right of every panel (a constrained-layout figure
    makes room for it), so it covers no curve."""
    figure.legend(handles, labels, title=title, loc="outside right center", fontsize="small")
