"""A sweep's figures (PNG + SVG): the Pareto view of the vehicles' delay against safety and against
the people's delay, every metric against pedestrian demand, and the Freezing Robot Problem (vehicle
delay against demand) on its own.

Each vehicle policy has one colour (by its place in ``VEHICLE_POLICIES``) and marker; with
[values] keys, each combination of their values is one line of that colour, lighter for earlier
values and with its own dash. Means over seeds are drawn with their 95% intervals (bands or error
bars), cut at 0 below since every metric is non-negative; one panel per pedestrian policy, panels
of one metric share their y range.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from chicken_traffic.plotting import outside_legend, pyplot, readable_log_axis, save_figure
from chicken_traffic.sumo.scenario import VEHICLE_POLICIES
from chicken_traffic.sumo.sweep import SweepSpec

AGAINST_DEMAND = [
    ("vehicle_mean_delay_s", "vehicle delay (s)", True),
    ("pedestrian_mean_delay_s", "pedestrian delay (s)", True),
    ("pedestrian_mean_waiting_s", "pedestrian waiting (s)", False),  # mostly near 0: a log axis magnifies hundredths
    ("near_misses_per_1000_interactions", "near misses\nper 1,000 interactions", False),
    ("collisions_sumo_per_1000_interactions", "SUMO contacts\nper 1,000 interactions", False),
]
"""The panels of ``comparison``: metric, axis label, logarithmic (delays span orders of magnitude)."""
PARETO_X = "vehicle_mean_delay_s"
PARETO = [
    ("collisions_sumo_moving_per_1000_interactions", "SUMO contacts with a moving car\nper 1,000 interactions", False),
    ("pedestrian_mean_delay_s", "mean pedestrian delay (s)", True),
]
"""The Pareto view's rows: y, axis label, logarithmic. Both have the vehicles' mean delay as x (log),
so a policy is as far left in one as in the other: what it buys the cars' time with, safety (top)
or the people's time (bottom), is read down a column."""
MARKERS = "osD^vP*Xh<>"
DASHES = ["-", "--", "-.", ":", (0, (5, 1, 1, 1, 1, 1)), (0, (1, 3))]
DEMAND_LABEL = "pedestrian demand (per hour per route)"


@dataclass(frozen=True)
class Series:
    """One line: a vehicle policy with one combination of [values], drawn in one style."""

    policy: str
    values: tuple[Any, ...]
    values_label: str
    """The varied [values] of the line, ``key=value, ...`` (empty without any)."""
    color: tuple[float, float, float]
    shade: float
    """How much lighter than the policy's colour (0: the colour itself)."""
    marker: str
    dash: Any

    def points(self, rows: list[dict[str, Any]], pedestrian_policy: str, columns: list[str]) -> list[dict[str, Any]]:
        """The line's rows for one pedestrian policy, by demand, only those with complete runs."""
        mine = [r for r in rows if r["policy"] == self.policy and r["pedestrian_policy"] == pedestrian_policy
                and tuple(r[c] for c in columns) == self.values and r["runs"]]
        return sorted(mine, key=lambda r: r["pedestrians_per_hour"])


def _text(value: Any, width: int = 24) -> str:
    """A value as a label: numbers in ``:g``; long text (a net's path) by its end, so the legend stays narrow."""
    text = f"{value:g}" if isinstance(value, float) else str(value)
    return text if len(text) <= width else "…" + text[-(width - 1):]


def _lighter(color: tuple[float, float, float], share: float) -> tuple[float, float, float]:
    """``color`` mixed with ``share`` of white."""
    return tuple(c + (1.0 - c) * share for c in color)


def series(spec: SweepSpec) -> list[Series]:
    """Every line of a sweep's figures: a policy's colour and marker, a [values] combination's lightness and dash."""
    from matplotlib.colors import to_rgb

    combinations = list(itertools.product(*spec.values.values()))
    varied = [i for i, values in enumerate(spec.values.values()) if len(values) > 1]  # one value: not worth a label
    lines = []
    for policy in spec.policies:
        index = VEHICLE_POLICIES.index(policy)
        base = to_rgb(f"C{index % 10}")
        for k, combination in enumerate(combinations):
            share = 0.55 * (1 - k / (len(combinations) - 1)) if len(combinations) > 1 else 0.0
            label = ", ".join(f"{spec.value_columns[i]}={_text(combination[i])}" for i in varied)
            lines.append(Series(policy, combination, label, _lighter(base, share), share, MARKERS[index % len(MARKERS)],
                                DASHES[k % len(DASHES)]))
    return lines


def _legend_handles(spec: SweepSpec, lines: list[Series]) -> tuple[list, list[str]]:
    """One entry per policy (its colour and marker) and, with [values], one per combination (its dash and shade)."""
    from matplotlib.lines import Line2D

    handles, labels = [], []
    for line in lines:
        if line.shade == 0.0:  # the policy's own colour: its last combination
            handles.append(Line2D([], [], color=line.color, marker=line.marker))
            labels.append(line.policy)
    for line in lines:
        if line.policy == lines[0].policy and line.values_label:
            handles.append(Line2D([], [], color=_lighter((0.2, 0.2, 0.2), line.shade), linestyle=line.dash))
            labels.append(line.values_label)
    return handles, labels


def _demand_axis(axes, demands: list[float]) -> None:
    """Demand on a logarithmic axis (symlog with a zero demand) labelled at the swept demands only."""
    from matplotlib.ticker import FixedLocator, FuncFormatter, NullLocator

    positive = [d for d in demands if d > 0]
    if len(positive) == len(demands):
        axes.set_xscale("log")
    else:
        axes.set_xscale("symlog", linthresh=min(positive, default=1.0))
    axes.xaxis.set_major_locator(FixedLocator(demands))
    axes.xaxis.set_major_formatter(FuncFormatter(lambda value, _: f"{value:g}"))
    axes.xaxis.set_minor_locator(NullLocator())


def _drawn(lines: list[Series], rows: list[dict[str, Any]], pedestrian_policy: str, spec: SweepSpec,
           metrics: list[str]) -> Iterator[tuple[Series, list[dict[str, Any]], bool]]:
    """Each line's points in one panel and whether its interval is drawn: not when an earlier line
    of its policy has the same ``metrics`` (a [values] key the policy ignores), so identical bands do not stack."""
    seen = set()
    for line in lines:
        points = line.points(rows, pedestrian_policy, spec.value_columns)
        means = (line.policy, *(p[m] for p in points for m in metrics))
        yield line, points, means not in seen
        seen.add(means)


def _band(axes, line: Series, points: list[dict[str, Any]], metric: str, interval: bool) -> None:
    """The line of a metric's means against demand and (with ``interval``) its 95% band, or its
    error bar for a single demand (a band needs two)."""
    x, y = [p["pedestrians_per_hour"] for p in points], [p[metric] for p in points]
    if interval and len(points) == 1:
        axes.errorbar(x, y, yerr=_error_bars(points, metric), color=line.color, marker=line.marker, capsize=3, markersize=4)
        return
    axes.plot(x, y, color=line.color, marker=line.marker, linestyle=line.dash, markersize=4)
    if interval:
        low, high = [max(p[f"{metric}_ci95_low"], 0.0) for p in points], [p[f"{metric}_ci95_high"] for p in points]
        axes.fill_between(x, low, high, color=line.color, alpha=0.15, linewidth=0)


def _panels_against_demand(spec: SweepSpec, rows: list[dict[str, Any]], metrics: list[tuple[str, str, bool]], title: str):
    """A figure of ``metrics`` (rows) against demand, one column per pedestrian policy."""
    plt = pyplot()
    lines = series(spec)
    columns = spec.pedestrian_policies
    figure, grid = plt.subplots(len(metrics), len(columns), figsize=(3.6 * len(columns) + 2.4, 2.5 * len(metrics) + 1.0),
                                squeeze=False, sharex=True, sharey="row", layout="constrained")
    for c, pedestrian_policy in enumerate(columns):
        for r, (metric, label, log) in enumerate(metrics):
            axes = grid[r][c]
            for line, points, interval in _drawn(lines, rows, pedestrian_policy, spec, [metric]):
                _band(axes, line, points, metric, interval)
            if log:
                _log_if_positive(axes, "y", [row[metric] for row in rows])
            _demand_axis(axes, list(spec.pedestrian_demand))
            axes.grid(alpha=0.3)  # major lines only: log minor lines crowd a small panel
            if c == 0:
                axes.set_ylabel(label)
            if r == 0:
                axes.set_title(f"pedestrians: {pedestrian_policy}")
            if r == len(metrics) - 1:
                axes.set_xlabel(DEMAND_LABEL)
    figure.suptitle(title)
    outside_legend(figure, *_legend_handles(spec, lines), title="vehicles")
    return figure


def _error_bars(points: list[dict[str, Any]], metric: str) -> list[list[float]]:
    """``[below, above]`` the means: the 95% interval as error bar lengths, cut at 0 below; 0 where
    there is none (one seed), which draws no bar, or where rounding puts the mean a hair outside its
    interval (equal runs), which matplotlib refuses as a negative length."""
    below = [min(p[metric] - p[f"{metric}_ci95_low"], p[metric]) for p in points]
    above = [p[f"{metric}_ci95_high"] - p[metric] for p in points]
    return [[max(value, 0.0) if math.isfinite(value) else 0.0 for value in side] for side in (below, above)]


def _log_if_positive(axes, which: str, values: list[float]) -> None:
    """The ``which`` ("x" or "y") axis logarithmic, labelled in plain numbers, when every finite value is
    positive: delays span orders of magnitude, but a log axis drops a 0 (no delay at all) without a trace."""
    finite = [v for v in values if math.isfinite(v)]
    if finite and min(finite) > 0:
        getattr(axes, f"set_{which}scale")("log")
        readable_log_axis(getattr(axes, f"{which}axis"))


def _pareto_panel(axes, lines: list[Series], rows: list[dict[str, Any]], pedestrian_policy: str, spec: SweepSpec,
                  metric: str) -> None:
    """One panel of the Pareto view: ``metric`` (y) against the mean vehicle delay (x), a line per policy
    through the demands, its markers growing with demand, error bars of both 95% intervals."""
    demands = sorted(spec.pedestrian_demand)
    size = lambda demand: 3 + 6 * demands.index(demand) / max(len(demands) - 1, 1)
    for line, points, interval in _drawn(lines, rows, pedestrian_policy, spec, [PARETO_X, metric]):
        x, y = ([p[m] for p in points] for m in (PARETO_X, metric))
        bars = {"xerr": _error_bars(points, PARETO_X), "yerr": _error_bars(points, metric)} if interval else {}
        axes.errorbar(x, y, **bars, color=line.color, ecolor=_lighter(line.color, 0.4), linestyle=line.dash, linewidth=1.2,
                      elinewidth=0.8, capsize=2)
        for p, xi, yi in zip(points, x, y):
            axes.plot([xi], [yi], marker=line.marker, color=line.color, markersize=size(p["pedestrians_per_hour"]))
    axes.grid(alpha=0.3)  # major lines only: log minor lines crowd a small panel


def pareto_figure(spec: SweepSpec, rows: list[dict[str, Any]]):
    """The Pareto view (:data:`PARETO`): a row per trade-off, a column per pedestrian policy; rows share
    their y range, every panel the x range, so one policy sits at one x in a column."""
    plt = pyplot()
    lines = series(spec)
    columns = spec.pedestrian_policies
    figure, grid = plt.subplots(len(PARETO), len(columns), figsize=(4.4 * len(columns) + 2.4, 3.4 * len(PARETO) + 1.0),
                                squeeze=False, sharex=True, sharey="row", layout="constrained")
    for r, (metric, label, log) in enumerate(PARETO):
        for c, pedestrian_policy in enumerate(columns):
            axes = grid[r][c]
            _pareto_panel(axes, lines, rows, pedestrian_policy, spec, metric)
            _log_if_positive(axes, "x", [row[PARETO_X] for row in rows])
            if log:
                _log_if_positive(axes, "y", [row[metric] for row in rows])
            if r == 0:
                axes.set_title(f"pedestrians: {pedestrian_policy}")
            if r == len(PARETO) - 1:
                axes.set_xlabel("mean vehicle delay (s)")
        grid[r][0].set_ylabel(label)
    demand_text = " → ".join(_text(d) for d in sorted(spec.pedestrian_demand))
    figure.suptitle(f"{spec.scenario.name}: the vehicles' delay against safety (top) and against the pedestrians' delay (bottom)\n"
                    "a policy left and high in the bottom row speeds cars up by holding people up\n"
                    f"markers grow with pedestrian demand ({demand_text} per hour); bars: 95% intervals")
    outside_legend(figure, *_legend_handles(spec, lines), title="vehicles")
    return figure


def plot_study(rows: list[dict[str, Any]], spec: SweepSpec, out_dir: Path) -> list[Path]:
    """``pareto``, ``comparison`` (every metric against demand) and ``vehicle_delay``, PNG and SVG each."""
    name = spec.scenario.name
    written = save_figure(pareto_figure(spec, rows), out_dir / "pareto")
    written += save_figure(_panels_against_demand(spec, rows, AGAINST_DEMAND,
                                                  f"{name}: vehicle policies against pedestrian demand (means over seeds, 95% intervals)"),
                           out_dir / "comparison")
    written += save_figure(_panels_against_demand(spec, rows, AGAINST_DEMAND[:1],
                                                  "The Freezing Robot Problem: vehicle delay against pedestrian demand"),
                           out_dir / "vehicle_delay")
    return written
