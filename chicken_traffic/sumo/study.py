"""A study's numbers: per-run rates by exposure, means over seeds with Student-t 95% intervals, and
the tables and report of a sweep (:mod:`chicken_traffic.sumo.sweep` runs it).

Statistics:

- rates per run: ``collisions_per_1000_interactions = 1000 * collisions / interactions`` (likewise
  near misses), NaN for a run without interactions (no exposure: the rate is undefined, not 0);
  ``collisions_per_hour = 3600 * collisions / sim_seconds`` (likewise near misses);
- over the seeds of one combination: the mean and ``mean ± t_{0.975, n-1} * s / sqrt(n)`` with ``s``
  the sample standard deviation (n - 1 in the denominator) of the n runs with a finite value;
  n = 1 has NaN bounds (one run says nothing about the spread), n = 0 a NaN mean.

Only complete runs enter the statistics; failed and interrupted runs are in ``results.parquet``.
"""

from __future__ import annotations

import csv
import importlib.util
import json
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from chicken_traffic.sumo.sweep import SweepResult, SweepSpec

COUNTED = ["vehicle_mean_delay_s", "pedestrian_mean_delay_s", "pedestrian_mean_waiting_s", "interactions", "games_played",
           "near_misses", "collisions", "collisions_sumo", "collisions_sumo_moving", "collisions_geometric",
           "collisions_vehicle_at_fault", "collisions_vehicle_at_fault_unconfirmed", "collisions_pedestrian_caused",
           "emergency_stops", "envelope_brakes", "vehicles_completed", "pedestrians_completed", "vehicles_unfinished",
           "vehicles_undeparted", "pedestrians_unfinished", "wall_seconds"]
"""Metrics of a run's summary the comparison averages (one a summary lacks counts as undefined): the
people's delay and waiting beside the cars' delay, so a policy that speeds cars by stopping people shows it."""
RATES = ["collisions_per_1000_interactions", "collisions_sumo_per_1000_interactions", "collisions_sumo_moving_per_1000_interactions",
         "near_misses_per_1000_interactions", "collisions_per_hour", "near_misses_per_hour"]
"""Metrics derived per run by :func:`exposure_rates`."""
METRICS = COUNTED + RATES
"""Every metric of ``comparison.csv``: each has its mean and ``_ci95_low``/``_ci95_high`` columns."""


def per_1000_interactions(count: float, interactions: float) -> float:
    """``1000 * count / interactions``; NaN without interactions (no exposure, no rate)."""
    return 1000.0 * count / interactions if interactions > 0 else math.nan


def per_hour(count: float, sim_seconds: float) -> float:
    """``3600 * count / sim_seconds``; NaN for a run that simulated no time."""
    return 3600.0 * count / sim_seconds if sim_seconds > 0 else math.nan


def exposure_rates(summary: dict[str, Any]) -> dict[str, float]:
    """A run's collisions and near misses per 1,000 interactions and per simulated hour."""
    return {
        "collisions_per_1000_interactions": per_1000_interactions(summary["collisions"], summary["interactions"]),
        # what every claim about contacts rests on: SUMO's own collision output (older summaries lack it)
        "collisions_sumo_per_1000_interactions": per_1000_interactions(summary.get("collisions_sumo", math.nan), summary["interactions"]),
        # ... of those, the ones with the car moving: the harm the Pareto plot weighs against delay
        "collisions_sumo_moving_per_1000_interactions": per_1000_interactions(summary.get("collisions_sumo_moving", math.nan),
                                                                              summary["interactions"]),
        "near_misses_per_1000_interactions": per_1000_interactions(summary["near_misses"], summary["interactions"]),
        "collisions_per_hour": per_hour(summary["collisions"], summary["sim_seconds"]),
        "near_misses_per_hour": per_hour(summary["near_misses"], summary["sim_seconds"]),
    }


def t_quantile_975(dof: int) -> float:
    """The 0.975 quantile of Student's t with ``dof`` degrees of freedom: the factor of a two-sided
    95% interval (12.706 for 1, 4.303 for 2, 2.262 for 9, 1.960 in the limit)."""
    from scipy.stats import t

    return float(t.ppf(0.975, dof))


def mean_ci95(values: Sequence[float | None]) -> tuple[float, float, float]:
    """``(mean, low, high)`` of the finite values: ``mean ± t_{0.975, n-1} * s / sqrt(n)``.

    None and NaN (a rate of a run without interactions) are left out; n = 1 gives NaN bounds,
    n = 0 NaN throughout.
    """
    finite = [float(v) for v in values if v is not None and math.isfinite(v)]
    n = len(finite)
    if n == 0:
        return math.nan, math.nan, math.nan
    mean = sum(finite) / n
    if n == 1:
        return mean, math.nan, math.nan
    s = math.sqrt(sum((v - mean) ** 2 for v in finite) / (n - 1))
    half = t_quantile_975(n - 1) * s / math.sqrt(n)
    return mean, mean - half, mean + half


def with_rates(record: dict[str, Any]) -> dict[str, Any]:
    """A run's record with its :func:`exposure_rates` (NaN for a run without a summary)."""
    has_summary = record.get("interactions") is not None and record.get("sim_seconds") is not None
    return {**record, **(exposure_rates(record) if has_summary else dict.fromkeys(RATES, math.nan))}


def aggregate(records: list[dict[str, Any]], group_columns: list[str], seeds: Sequence[int] | None = None) -> list[dict[str, Any]]:
    """One row per combination of ``group_columns`` (first-seen order) over its complete runs: for
    every metric its mean and 95% interval over seeds (:func:`mean_ci95`), plus ``runs`` (complete
    ones), ``seeds`` (theirs), ``failed`` and ``complete`` (every one of ``seeds``, when given, ran to the end)."""
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for record in records:
        groups.setdefault(tuple(json.dumps(record[c]) for c in group_columns), []).append(record)
    rows = []
    for group in groups.values():
        done = sorted((r for r in group if r["status"] == "complete"), key=lambda r: r["seed"])
        wanted = set(seeds) if seeds is not None else {r["seed"] for r in group}
        row = {c: group[0][c] for c in group_columns}
        row.update(runs=len(done), seeds=" ".join(str(r["seed"]) for r in done), failed=sum(r["status"] == "failed" for r in group),
                   complete={r["seed"] for r in done} == wanted)
        for metric in METRICS:
            row[metric], row[f"{metric}_ci95_low"], row[f"{metric}_ci95_high"] = mean_ci95([with_rates(r).get(metric) for r in done])
        rows.append(row)
    return rows


def comparison_columns(group_columns: list[str]) -> list[str]:
    """The columns of ``comparison.csv``: the group keys, the counts, then each metric's mean and interval."""
    return [*group_columns, "runs", "seeds", "failed", "complete",
            *(column for m in METRICS for column in (m, f"{m}_ci95_low", f"{m}_ci95_high"))]


def write_table(rows: list[dict[str, Any]], group_columns: list[str], path: Path) -> None:
    """``comparison.csv``: one row per group (see :func:`comparison_columns`)."""
    columns = comparison_columns(group_columns)
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, columns)
        writer.writeheader()
        writer.writerows({k: row[k] for k in columns} for row in rows)


def write_results(records: list[dict[str, Any]], path: Path) -> None:
    """``results.parquet``: one row per run, columns in first-seen order (the spec keys first), rates included."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    rows = [with_rates(r) for r in records]
    columns = list(dict.fromkeys(key for row in rows for key in row))
    pq.write_table(pa.table({c: [row.get(c) for row in rows] for c in columns}), path)


def _estimate(fmt: str) -> Callable[[dict[str, Any], str], str]:
    """A cell: the mean and, where the interval exists, its half width (``1.65 ±0.20``)."""
    def cell(row: dict[str, Any], metric: str) -> str:
        mean, high = row[metric], row[f"{metric}_ci95_high"]
        if not math.isfinite(mean):
            return "-"
        return fmt.format(mean) + (f" ±{fmt.format(high - mean)}" if math.isfinite(high) else "")
    return cell


SHOWN = [
    ("vehicle_mean_delay_s", "veh delay s", _estimate("{:.2f}")),
    ("pedestrian_mean_delay_s", "ped delay s", _estimate("{:.2f}")),
    ("pedestrian_mean_waiting_s", "ped waiting s", _estimate("{:.2f}")),
    ("interactions", "interactions", _estimate("{:.1f}")),
    ("games_played", "games", _estimate("{:.1f}")),
    ("near_misses", "near misses", _estimate("{:.1f}")),
    ("collisions_sumo", "SUMO contacts", _estimate("{:.1f}")),
    ("collisions_sumo_per_1000_interactions", "SUMO/1k int", _estimate("{:.2f}")),
]
"""The metrics of the printed table and the report (means ± half the 95% interval)."""
GROUP_TITLES = {"pedestrian_policy": "pedestrians", "pedestrians_per_hour": "ped/h", "policy": "vehicles"}


def table_cells(rows: list[dict[str, Any]], group_columns: list[str]) -> tuple[list[str], list[list[str]]]:
    """The header and cells of the comparison as a person reads it: group keys, runs, estimates, complete."""
    header = [GROUP_TITLES.get(c, c) for c in group_columns] + ["runs"] + [title for _, title, _ in SHOWN] + ["complete"]
    text = lambda value: f"{value:g}" if isinstance(value, float) else str(value)
    lines = [[text(row[c]) for c in group_columns] + [str(row["runs"])] + [cell(row, metric) for metric, _, cell in SHOWN]
             + [str(row["complete"])] for row in rows]
    return header, lines


def format_table(rows: list[dict[str, Any]], group_columns: list[str]) -> str:
    """The comparison as a plain-text table (means over seeds ± half their 95% interval)."""
    header, lines = table_cells(rows, group_columns)
    widths = [max(len(h), *(len(line[i]) for line in lines)) if lines else len(h) for i, h in enumerate(header)]
    render = lambda cells: "  ".join(cell.rjust(width) for cell, width in zip(cells, widths))
    return "\n".join([render(header), render(["-" * w for w in widths]), *map(render, lines)])


def markdown_table(rows: list[dict[str, Any]], group_columns: list[str]) -> str:
    """The comparison as a Markdown table (the report's)."""
    header, lines = table_cells(rows, group_columns)
    render = lambda cells: "| " + " | ".join(cells) + " |"
    return "\n".join([render(header), render(["---"] * len(header)), *map(render, lines)])


def write_report(spec: SweepSpec, result: SweepResult, rows: list[dict[str, Any]], figures: list[Path], path: Path) -> None:
    """``report.md``: what was run, the figures (PNG) and the table, the failed runs' errors."""
    lists = [("vehicle policies", spec.policies), ("pedestrian policies", spec.pedestrian_policies),
             ("pedestrian demand (per hour)", spec.pedestrian_demand), ("seeds", spec.seeds), *spec.values.items()]
    state = "complete" if result.complete else ("INCOMPLETE: interrupted" if result.interrupted else "with failed runs")
    lines = [f"# Sweep of {spec.scenario.name}", "",
             f"{len(result.records)} of {result.planned} runs recorded ({state}); "
             f"{sum(r['status'] == 'complete' for r in result.records)} complete, {len(result.failed)} failed.", ""]
    lines += [f"- {name}: {', '.join(f'{v:g}' if isinstance(v, float) else str(v) for v in values)}" for name, values in lists]
    lines += ["", "Means over seeds ± half the Student-t 95% interval (none with one seed). Delays count every agent "
              "due within the run with its delay so far, unfinished trips and cars still waiting to enter included; "
              "a person's waiting is the time it stood still (part of its delay); rates per 1,000 interactions are "
              "undefined (left out) for runs without interactions.", ""]
    lines += [f"![{figure.stem}]({figure.name})" for figure in figures if figure.suffix == ".png"]
    lines += ["", markdown_table(rows, spec.group_columns), ""]
    if result.failed:
        lines += ["## Failed runs", ""] + [f"- `{r['run_dir']}` ({r['attempts']} attempts): {r['error']}" for r in result.failed] + [""]
    lines += ["Every run: `results.parquet`; every group with its intervals: `comparison.csv`; each run's outputs: `runs/`.", ""]
    path.write_text("\n".join(lines))


def write_outputs(spec: SweepSpec, result: SweepResult, out_dir: Path) -> tuple[list[dict[str, Any]], list[Path]]:
    """Every output of a sweep in ``out_dir``; returns the comparison rows and the paths written,
    the Pareto figure first. Figures need matplotlib (the ``plot`` extra); without it they are left out."""
    rows = aggregate(result.records, spec.group_columns, spec.seeds)
    written = [out_dir / "results.parquet", out_dir / "comparison.csv", out_dir / "summaries.json"]
    write_results(result.records, written[0])
    write_table(rows, spec.group_columns, written[1])
    summaries = [{k: v for k, v in r.items() if k not in ("status", "attempts", "error", "run_dir")} for r in result.records
                 if r["status"] != "failed"]
    written[2].write_text(json.dumps({"complete": result.complete, "runs": summaries}, indent=2) + "\n")
    figures: list[Path] = []
    if importlib.util.find_spec("matplotlib") is not None and any(row["runs"] for row in rows):  # else the tables say it all
        from chicken_traffic.sumo.plots import plot_study

        figures = plot_study(rows, spec, out_dir)
    write_report(spec, result, rows, figures, out_dir / "report.md")
    return rows, [*figures, out_dir / "report.md", *written]
