"""Comparisons: one scenario under every combination of policies, pedestrian demands and seeds.

Runs go to separate processes (libsumo is one simulation per process), on this machine or on a
Dask cluster; results are averaged over seeds into one row per (pedestrian policy, pedestrian
demand, vehicle policy).
"""

from __future__ import annotations

import csv
import json
from collections.abc import Iterator
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from chicken_traffic.errors import ChickenInputError
from chicken_traffic.sumo.scenario import Scenario

TABLE_COLUMNS = [
    ("pedestrian_policy", "pedestrians", "{}"),
    ("pedestrians_per_hour", "ped/h", "{:g}"),
    ("policy", "vehicles", "{}"),
    ("runs", "runs", "{}"),
    ("vehicle_mean_delay_s", "veh delay s", "{:.2f}"),
    ("pedestrian_mean_delay_s", "ped delay s", "{:.2f}"),
    ("interactions", "interactions", "{:.1f}"),
    ("games_played", "games", "{:.1f}"),
    ("near_misses", "near misses", "{:.1f}"),
    ("collisions", "collisions", "{:.1f}"),
    ("complete", "complete", "{}"),
]
AVERAGED = ["vehicle_mean_delay_s", "pedestrian_mean_delay_s", "interactions", "games_played", "near_misses", "collisions",
            "collisions_sumo", "collisions_geometric", "vehicles_completed", "pedestrians_completed", "wall_seconds"]


def run_name(policy: str, pedestrian_policy: str, demand: float, seed: int) -> str:
    return f"{policy}__{pedestrian_policy}__ped{demand:g}__seed{seed}"


def _one_run(scenario: Scenario, policy: str, pedestrian_policy: str, out_dir: Path) -> dict[str, Any]:
    from chicken_traffic.sumo.runner import simulate

    try:
        return simulate(scenario, policy, pedestrian_policy, out_dir, progress=False)
    except KeyboardInterrupt:  # the run itself wrote its partial outputs
        return json.loads((out_dir / "summary.json").read_text()) if (out_dir / "summary.json").exists() else {}


@contextmanager
def run_executor(jobs: int, dask: str | None = None) -> Iterator[Executor]:
    """Where the runs go: ``jobs`` local processes, or a Dask cluster.

    ``dask``: a scheduler address (``tcp://host:8786``; its workers need one thread each, since
    libsumo runs one simulation per process, and the output directory on a shared file system),
    or ``"local"``: a LocalCluster of ``jobs`` single-threaded worker processes on loopback.
    """
    if dask is None:
        with ProcessPoolExecutor(max_workers=max(1, jobs)) as pool:
            yield pool
        return
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ChickenInputError("--dask needs Dask: pip install 'chicken-traffic[dask]'") from None

    cluster = None
    if dask == "local":
        cluster = LocalCluster(n_workers=max(1, jobs), threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=None)
    try:
        # an address that does not answer fails after Dask's distributed.comm.timeouts.connect
        with Client(cluster if cluster is not None else dask) as client:
            yield client.get_executor(pure=False)
    finally:
        if cluster is not None:
            cluster.close()


def run_matrix(scenario: Scenario, policies: list[str], pedestrian_policies: list[str], seeds: list[int],
               demands: list[float], out_dir: Path, jobs: int = 2, progress: bool = True,
               dask: str | None = None) -> tuple[list[dict[str, Any]], bool]:
    """Run every combination (see :func:`run_executor` for ``jobs`` and ``dask``); returns the
    summaries of the finished runs and whether all finished."""
    from tqdm import tqdm

    tasks = []
    for demand in demands:
        for seed in seeds:
            variant = scenario.with_overrides(**{"seed": seed, "pedestrians.per_hour": demand})
            for pedestrian_policy in pedestrian_policies:
                for policy in policies:
                    tasks.append((variant, policy, pedestrian_policy, out_dir / "runs" / run_name(policy, pedestrian_policy, demand, seed)))
    summaries: list[dict[str, Any]] = []
    complete = True
    with run_executor(jobs, dask) as pool, tqdm(total=len(tasks), unit="run", disable=not progress,
                                                desc=f"compare {scenario.name}") as bar:
        futures = [pool.submit(_one_run, *task) for task in tasks]
        try:
            for future in as_completed(futures):
                summary = future.result()
                if summary:
                    summaries.append(summary)
                    complete &= bool(summary.get("complete"))
                bar.update(1)
                bar.set_postfix(games=sum(s.get("games_played", 0) for s in summaries), refresh=False)
        except KeyboardInterrupt:
            complete = False
            for future in futures:
                future.cancel()
            summaries += [f.result() for f in futures if f.done() and not f.cancelled() and f.exception() is None and f.result() not in summaries]
    return summaries, complete and len(summaries) == len(tasks)


def aggregate(summaries: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Mean over seeds of each (pedestrian policy, demand, vehicle policy); sorted for reading."""
    groups: dict[tuple, list[dict[str, Any]]] = {}
    for summary in summaries:
        key = (summary["pedestrian_policy"], summary["pedestrians_per_hour"], summary["policy"])
        groups.setdefault(key, []).append(summary)
    rows = []
    for (pedestrian_policy, demand, policy), group in sorted(groups.items()):
        row = {"pedestrian_policy": pedestrian_policy, "pedestrians_per_hour": demand, "policy": policy, "runs": len(group),
               "seeds": " ".join(str(s["seed"]) for s in sorted(group, key=lambda s: s["seed"])),
               "complete": all(s.get("complete") for s in group)}
        for key in AVERAGED:
            values = [s[key] for s in group if s.get(key) is not None]
            row[key] = float(np.mean(values)) if values else float("nan")
        rows.append(row)
    return rows


def format_table(rows: list[dict[str, Any]]) -> str:
    """The comparison as a plain-text table (means over seeds)."""
    header = [title for _, title, _ in TABLE_COLUMNS]
    lines = [[fmt.format(row[key]) for key, _, fmt in TABLE_COLUMNS] for row in rows]
    widths = [max(len(h), *(len(line[i]) for line in lines)) if lines else len(h) for i, h in enumerate(header)]
    render = lambda cells: "  ".join(cell.rjust(width) for cell, width in zip(cells, widths))
    return "\n".join([render(header), render(["-" * w for w in widths]), *map(render, lines)])


def write_table(rows: list[dict[str, Any]], path: Path) -> None:
    columns = ["pedestrian_policy", "pedestrians_per_hour", "policy", "runs", "seeds", "complete", *AVERAGED]
    with path.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, columns)
        writer.writeheader()
        writer.writerows({k: row[k] for k in columns} for row in rows)
