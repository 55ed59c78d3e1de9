"""Comparison figures (PNG + SVG): delays and their price in near misses and collisions."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from chicken_traffic.plotting import pyplot, save_figure

METRICS = [
    ("vehicle_mean_delay_s", "vehicle delay (s)"),
    ("pedestrian_mean_delay_s", "pedestrian delay (s)"),
    ("near_misses", "near misses per run"),
    ("collisions", "collisions per run"),
]
STYLE = {"chicken": ("tab:orange", "o"), "sumo-default": ("tab:gray", "s"), "always-yield": ("tab:blue", "^"),
         "never-yield": ("tab:red", "v")}


def _panel(axes, rows: list[dict[str, Any]], pedestrian_policy: str, metric: str) -> None:
    policies = sorted({r["policy"] for r in rows}, key=lambda p: list(STYLE).index(p) if p in STYLE else 99)
    for policy in policies:
        points = sorted((r["pedestrians_per_hour"], r[metric]) for r in rows
                        if r["policy"] == policy and r["pedestrian_policy"] == pedestrian_policy)
        color, marker = STYLE.get(policy, (None, "."))
        axes.plot([p[0] for p in points], [p[1] for p in points], marker=marker, color=color, label=policy)
    if metric.endswith("delay_s"):
        axes.set_yscale("log")  # always-yield's freeze is hundreds of times the others' delay
    axes.grid(alpha=0.3, which="both")


def plot_comparison(rows: list[dict[str, Any]], out_dir: Path, scenario: str) -> list[Path]:
    """``comparison``: every metric against pedestrian demand, one column per pedestrian policy;
    ``vehicle_delay``: the Freezing Robot Problem on its own (vehicle delay against demand)."""
    plt = pyplot()
    pedestrian_policies = sorted({r["pedestrian_policy"] for r in rows})
    written = []
    figure, grid = plt.subplots(len(METRICS), len(pedestrian_policies), figsize=(4.2 * len(pedestrian_policies), 2.6 * len(METRICS)),
                                squeeze=False, sharex=True)
    for column, pedestrian_policy in enumerate(pedestrian_policies):
        for row_index, (metric, label) in enumerate(METRICS):
            axes = grid[row_index][column]
            _panel(axes, rows, pedestrian_policy, metric)
            if column == 0:
                axes.set_ylabel(label)
            if row_index == 0:
                axes.set_title(f"pedestrians: {pedestrian_policy}")
            if row_index == len(METRICS) - 1:
                axes.set_xlabel("pedestrian demand (per hour per route)")
    grid[0][0].legend(fontsize="small", title="vehicles")
    figure.suptitle(f"{scenario}: vehicle policies against pedestrian demand (means over seeds)", y=1.01)
    written += save_figure(figure, out_dir / "comparison")

    figure, grid = plt.subplots(1, len(pedestrian_policies), figsize=(4.6 * len(pedestrian_policies), 3.6), squeeze=False, sharey=True)
    for column, pedestrian_policy in enumerate(pedestrian_policies):
        axes = grid[0][column]
        _panel(axes, rows, pedestrian_policy, "vehicle_mean_delay_s")
        axes.set_title(f"pedestrians: {pedestrian_policy}")
        axes.set_xlabel("pedestrian demand (per hour per route)")
    grid[0][0].set_ylabel("vehicle delay (s)")
    grid[0][0].legend(fontsize="small", title="vehicles")
    figure.suptitle("The Freezing Robot Problem: always-yield delay grows with pedestrian demand", y=1.03)
    written += save_figure(figure, out_dir / "vehicle_delay")
    return written
