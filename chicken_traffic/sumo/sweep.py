"""Sweeps: one scenario under the product of policies, pedestrian policies, demands, seeds and any
scenario keys' values, run resumably on a local process pool or a Dask cluster.

A sweep is a :class:`SweepSpec`, read from a TOML file (:func:`load_spec`) or built from
``compare``'s flags (:func:`make_spec`). :func:`plan` turns it into one :class:`RunTask` per
combination, each with its own directory under ``OUT/runs``; :func:`run_sweep` runs the tasks that
are not finished yet. A run is finished when its ``summary.json`` says ``complete`` and records the
same spec values and scenario as the task (so a changed spec or scenario reruns it); a failing run
is tried :data:`ATTEMPTS` times, then recorded as failed (``failure.json``) while the sweep goes on.

Executors (:func:`run_executor`): ``jobs`` local processes by default, or a Dask cluster. On a
SLURM cluster, start the scheduler and workers with dask-jobqueue in a Python process that stays
up while the sweep runs::

    cluster = SLURMCluster(cores=1, processes=1, memory="1GB", walltime="04:00:00",
                           scheduler_options={"port": 8786},
                           job_script_prologue=["source /shared/chicken-traffic/.venv/bin/activate"])
    cluster.scale(jobs=64)           # 64 single-threaded workers: libsumo runs one simulation per process
    print(cluster.scheduler_address)

and pass that address as ``--dask``. The workers need this package installed and ``--out`` on a
file system they share; a crosswalk run peaks at about 150 MB, a 3,000-agent grid run at about 210 MB.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import multiprocessing
import os
import re
import signal
from collections.abc import Iterator
from concurrent.futures import FIRST_COMPLETED, Executor, Future, ProcessPoolExecutor, wait
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from chicken_traffic.errors import ChickenInputError
from chicken_traffic.sumo.nets import resolve_net
from chicken_traffic.sumo.scenario import (PEDESTRIAN_POLICIES, VEHICLE_POLICIES, Scenario, default_config, load_scenario,
                                          read_toml)

SPEC_KEYS = ("scenario", "policies", "pedestrian_policies", "pedestrian_demand", "seeds", "decisions", "values")
"""The top-level keys of a spec file."""
RESERVED_VALUES = {"seed": "seeds", "policy": "policies", "pedestrians.policy": "pedestrian_policies",
                   "pedestrians.per_hour": "pedestrian_demand"}
"""Scenario keys the spec's own lists set, so [values] may not: key -> the list to use instead."""
RUN_COLUMNS = ("policy", "pedestrian_policy", "pedestrians_per_hour", "seed")
"""The spec values every run has; a sweep's [values] keys follow them."""
ATTEMPTS = 2
"""A failing run is tried once more before it is recorded as failed."""
FAILURE_FILE = "failure.json"
GRACE_S = 30
"""Seconds: how long an interrupted sweep waits for the runs in flight to write their partial outputs."""


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: every list non-empty, without repeats, every value checked against the scenario."""

    scenario: Scenario
    policies: tuple[str, ...]
    pedestrian_policies: tuple[str, ...]
    pedestrian_demand: tuple[float, ...]
    seeds: tuple[int, ...]
    values: dict[str, tuple[Any, ...]] = field(default_factory=dict)
    """Dotted scenario key -> its values (as validated: numbers are floats)."""
    decisions: bool = False

    @property
    def value_columns(self) -> list[str]:
        return list(self.values)

    @property
    def group_columns(self) -> list[str]:
        """Every spec key but the seed: what the comparison groups runs by."""
        return [c for c in RUN_COLUMNS if c != "seed"] + self.value_columns


@dataclass(frozen=True)
class RunTask:
    """One run of a sweep: its spec values, its scenario and its directory."""

    spec: dict[str, Any]
    scenario: Scenario
    sweep_dir: Path
    decisions: bool

    @property
    def name(self) -> str:
        return run_name(self.spec)

    @property
    def out_dir(self) -> Path:
        return self.sweep_dir / "runs" / self.name

    @property
    def record(self) -> dict[str, Any]:
        """What a finished run's ``summary.json`` records under ``run`` (as JSON reads it back): its
        spec values, its whole scenario and whether it wrote decisions.csv (asking for them reruns it)."""
        return json.loads(json.dumps({"spec": self.spec, "scenario": self.scenario.config, "decisions": self.decisions}))


def _error(message: str) -> ChickenInputError:
    return ChickenInputError(f"sweep spec: {message}")


def _nonempty_list(name: str, value: Any) -> list[Any]:
    if not isinstance(value, list) or not value:
        raise _error(f"{name} must be a non-empty list, got {value!r}")
    return value


def _no_repeats(name: str, values: list[Any]) -> tuple[Any, ...]:
    seen = [json.dumps(v, sort_keys=True) for v in values]
    repeated = sorted({text for text in seen if seen.count(text) > 1})
    if repeated:
        raise _error(f"{name} lists {', '.join(repeated)} more than once")
    return tuple(values)


def _choices(name: str, value: Any, allowed: tuple[str, ...]) -> tuple[str, ...]:
    for item in _nonempty_list(name, value):
        if item not in allowed:
            raise _error(f"{name}: {item!r} is not one of {', '.join(allowed)}")
    return _no_repeats(name, value)


def _scenario_value(dotted: str) -> None:
    """Check that ``dotted`` names a scenario value (not a table) that [values] may set."""
    if dotted in RESERVED_VALUES:
        raise _error(f"[values] may not set {dotted!r}: list it in {RESERVED_VALUES[dotted]!r}")
    node: Any = default_config()
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            raise _error(f"[values] key {dotted!r} is not a scenario key (see chicken_traffic.sumo.scenario.default_config)")
        node = node[part]
    if isinstance(node, dict):
        raise _error(f"[values] key {dotted!r} is a table; name one of its keys ({', '.join(dotted + '.' + k for k in node)})")


def _lookup(config: dict[str, Any], dotted: str) -> Any:
    for part in dotted.split("."):
        config = config[part]
    return config


def _validated(scenario: Scenario, name: str, changes: dict[str, Any]) -> Scenario:
    """``scenario.with_overrides(**changes)``, its error prefixed with where the values came from."""
    try:
        return scenario.with_overrides(**changes)
    except ChickenInputError as exc:
        raise _error(f"{name}: {exc}") from None


def _flat(values: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """[values] with TOML's nested tables (``penalties.vehicle_s = [...]`` unquoted) as dotted keys."""
    flat: dict[str, Any] = {}
    for key, value in values.items():
        if isinstance(value, dict):
            flat.update(_flat(value, f"{prefix}{key}."))
        else:
            flat[prefix + key] = value
    return flat


def make_spec(scenario: Scenario, policies: list[str] | None = None, pedestrian_policies: list[str] | None = None,
              pedestrian_demand: list[float] | None = None, seeds: list[int] | None = None,
              values: dict[str, list[Any]] | None = None, decisions: bool = False) -> SweepSpec:
    """Validate a sweep before anything runs; a list left out is the scenario's one value (every
    vehicle policy for ``policies``). Every combination of [values] is applied to the scenario once,
    so a bad value or a bad pair of values is one ChickenInputError here, not a failed run later."""
    policies = _choices("'policies'", list(VEHICLE_POLICIES) if policies is None else policies, VEHICLE_POLICIES)
    pedestrian_policies = _choices("'pedestrian_policies'", [scenario["pedestrians"]["policy"]] if pedestrian_policies is None
                                   else pedestrian_policies, PEDESTRIAN_POLICIES)
    seeds = _nonempty_list("'seeds'", [scenario["seed"]] if seeds is None else seeds)
    if any(isinstance(s, bool) or not isinstance(s, int) or s < 0 for s in seeds):
        raise _error(f"'seeds' must be non-negative integers, got {seeds!r}")
    demands = _nonempty_list("'pedestrian_demand'", [scenario["pedestrians"]["per_hour"]] if pedestrian_demand is None
                             else pedestrian_demand)
    demands = _no_repeats("'pedestrian_demand'", [_validated(scenario, "'pedestrian_demand'", {"pedestrians.per_hour": d})
                                                  ["pedestrians"]["per_hour"] for d in demands])
    if not isinstance(decisions, bool):
        raise _error(f"'decisions' must be true or false, got {decisions!r}")
    if not isinstance(values or {}, dict):
        raise _error(f"[values] must be a table of scenario keys, got {values!r}")
    normalised: dict[str, tuple[Any, ...]] = {}
    for key, listed in _flat(values or {}).items():
        _scenario_value(key)
        name = f"[values] {key!r}"
        checked = [_lookup(_validated(scenario, f"{name} = {v!r}", {key: v}).config, key) for v in _nonempty_list(name, listed)]
        normalised[key] = _no_repeats(name, checked)
    for combination in itertools.product(*normalised.values()):
        _validated(scenario, "[values] " + ", ".join(f"{k} = {v!r}" for k, v in zip(normalised, combination)),
                   dict(zip(normalised, combination)))
    for net in normalised.get("net", (scenario["net"],)):
        resolve_net(net)  # a missing net is bad input, not a failed run; a net of sumo_nets/ is built once, here
    return SweepSpec(scenario, policies, pedestrian_policies, demands, _no_repeats("'seeds'", seeds), normalised, decisions)


def load_spec(path: str | Path) -> SweepSpec:
    """Read a sweep spec (TOML; see the module docstring of :mod:`chicken_traffic.commands.sweep`)."""
    path = Path(path)
    data = read_toml(path, "sweep spec")
    unknown = [key for key in data if key not in SPEC_KEYS]
    if unknown:
        raise _error(f"unknown key {unknown[0]!r}; allowed: {', '.join(SPEC_KEYS)}")
    if not isinstance(data.get("scenario"), str):
        raise _error("'scenario' must name the scenario TOML file (relative to the spec), e.g. scenario = \"crosswalk.toml\"")
    scenario = load_scenario(path.parent / data["scenario"])
    return make_spec(scenario, data.get("policies"), data.get("pedestrian_policies"), data.get("pedestrian_demand"),
                     data.get("seeds"), data.get("values"), data.get("decisions", False))


def value_text(value: Any) -> str:
    """A value as it appears in a run's directory name: whole numbers without ``.0``, anything
    outside ``[A-Za-z0-9._+-]`` replaced and the value's hash appended (so names stay distinct)."""
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        text = str(int(value))
    elif isinstance(value, (int, float, str)) and not isinstance(value, bool):
        text = str(value)
    else:
        text = json.dumps(value)
    safe = re.sub(r"[^A-Za-z0-9._+-]+", "-", text)[:40]
    if safe == text:
        return text
    return f"{safe}~{hashlib.sha1(json.dumps(value).encode()).hexdigest()[:8]}"


def run_name(spec: dict[str, Any]) -> str:
    """A run's directory name, e.g. ``chicken__assertive__ped200__seed0__penalties.vehicle_s=1000``."""
    parts = [spec["policy"], spec["pedestrian_policy"], f"ped{value_text(spec['pedestrians_per_hour'])}", f"seed{spec['seed']}"]
    parts += [f"{key}={value_text(value)}" for key, value in spec.items() if key not in RUN_COLUMNS]
    return "__".join(parts)


def plan(spec: SweepSpec, out_dir: Path) -> list[RunTask]:
    """Every run of the sweep, in a fixed order (pedestrian policy, demand, vehicle policy, values, seed)."""
    tasks = []
    for pedestrian_policy, demand, policy, combination, seed in itertools.product(
            spec.pedestrian_policies, spec.pedestrian_demand, spec.policies, itertools.product(*spec.values.values()), spec.seeds):
        values = dict(zip(spec.values, combination))
        run = {"policy": policy, "pedestrian_policy": pedestrian_policy, "pedestrians_per_hour": demand, "seed": seed, **values}
        scenario = spec.scenario.with_overrides(**{"seed": seed, "pedestrians.per_hour": demand, **values})
        tasks.append(RunTask(run, scenario, out_dir, spec.decisions))
    return tasks


def finished_summary(task: RunTask) -> dict[str, Any] | None:
    """The summary of a task's earlier complete run with the same spec values and scenario, else None."""
    try:
        summary = json.loads((task.out_dir / "summary.json").read_text())
    except (OSError, ValueError):
        return None
    return summary if summary.get("complete") is True and summary.get("run") == task.record else None


# -- execution ------------------------------------------------------------------------------

_worker = {"running": False, "interrupted": False, "stopped": False}
"""A pool worker's state: a run in progress, that run interrupted already, the sweep stopped."""


def _interrupt_run(signum: int, frame: Any) -> None:
    """A pool worker's SIGINT: the sweep is stopped, so runs the pool had queued do not start, and
    the run in progress stops once (it then writes its partial outputs). Never an exception while
    idle, so a Ctrl-C does not kill a worker between runs with a traceback."""
    _worker["stopped"] = True
    if _worker["running"] and not _worker["interrupted"]:
        _worker["interrupted"] = True
        raise KeyboardInterrupt


def _pool_worker_signals() -> None:
    """Initializer of the local pool's workers (forked with the parent's SIGTERM handler)."""
    signal.signal(signal.SIGINT, _interrupt_run)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


@contextmanager
def run_executor(jobs: int, dask: str | None = None) -> Iterator[Executor]:
    """Where the runs go: ``jobs`` local processes, or a Dask cluster.

    ``dask``: a scheduler address (``tcp://host:8786``; its workers need one thread each, since
    libsumo runs one simulation per process, and the output directory on a shared file system),
    or ``"local"``: a LocalCluster of ``jobs`` single-threaded worker processes on loopback.
    """
    if dask is None:
        with ProcessPoolExecutor(max_workers=max(1, jobs), initializer=_pool_worker_signals) as pool:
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


def execute(task: RunTask) -> dict[str, Any]:
    """Run one task (in a worker); returns ``{"status": complete|incomplete|failed|cancelled, "summary", "error"}``
    (cancelled: the sweep was stopped before the run started).

    A complete run's ``summary.json`` is rewritten (atomically) with the task's :attr:`RunTask.record`,
    which is what makes it count as finished on a later pass.
    """
    from chicken_traffic.sumo.metrics import write_summary
    from chicken_traffic.sumo.runner import simulate

    spec, summary_path = task.spec, task.out_dir / "summary.json"
    if _worker["stopped"]:
        return {"status": "cancelled"}
    _worker.update(running=True, interrupted=False)
    try:
        # a run that started has its directory, even one stopped while its net is still being read
        task.out_dir.mkdir(parents=True, exist_ok=True)
        # a study's runs are many: their outputs go gzipped (interactions.csv.gz, tripinfo.xml.gz, ...)
        summary = simulate(task.scenario, spec["policy"], spec["pedestrian_policy"], task.out_dir, progress=False,
                           decisions=task.decisions, compressed=True)
        # the run is over: an interrupt from here on stops the sweep, not this run's bookkeeping (a
        # run that finished as the sweep was stopped was recorded incomplete, its summary.json written)
        _worker["running"] = False
        if summary["complete"]:
            write_summary(summary_path, {**summary, "run": task.record})
            (task.out_dir / FAILURE_FILE).unlink(missing_ok=True)
        return {"status": "complete" if summary["complete"] else "incomplete", "summary": summary}
    except KeyboardInterrupt:  # before or after SUMO's loop (the loop itself returns an incomplete summary)
        return {"status": "incomplete", "summary": None}
    except Exception as exc:  # any failure of one run is recorded; the sweep goes on
        return {"status": "failed", "error": f"{type(exc).__name__}: {exc}"}
    finally:
        _worker["running"] = False


def _outcome(future: Future) -> dict[str, Any]:
    """A finished future's result; a worker that died or a cancelled run counts as a failed attempt."""
    try:
        return future.result()
    except BaseException as exc:  # noqa: BLE001 - BrokenProcessPool, a killed Dask worker, CancelledError
        return {"status": "failed", "error": f"{type(exc).__name__}: {exc}"}


@contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """SIGTERM (a scheduler's kill, ``timeout``) stops a sweep or a ``simulate`` run like Ctrl-C: what finished is kept."""
    def interrupt(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def _drain(running: list[Future], local_pool: bool) -> set[Future]:
    """After an interrupt: the runs in flight (or queued in the pool) that ended within :data:`GRACE_S`.

    The local pool's workers are sent SIGINT (see :func:`_interrupt_run`): a SIGINT to this process
    alone, or a SIGTERM, does not reach them; one that had the terminal's Ctrl-C already is not hurt.
    """
    if local_pool:
        for child in multiprocessing.active_children():
            try:
                os.kill(child.pid, signal.SIGINT)
            except ProcessLookupError:
                pass
    return wait(running, timeout=GRACE_S).done


@dataclass
class SweepResult:
    """A sweep's runs in plan order, each a record (spec values, status, attempts, error, run_dir and
    the run's summary); runs never started (the sweep was interrupted first) have no record."""

    records: list[dict[str, Any]]
    planned: int
    interrupted: bool

    @property
    def complete(self) -> bool:
        return not self.interrupted and len(self.records) == self.planned and all(r["status"] == "complete" for r in self.records)

    @property
    def failed(self) -> list[dict[str, Any]]:
        return [r for r in self.records if r["status"] == "failed"]


def _record(task: RunTask, outcome: dict[str, Any], attempts: int, errors: list[str]) -> dict[str, Any]:
    """A run's row: its spec values first, then how it went, then its summary (minus the run record)."""
    summary = {k: v for k, v in (outcome.get("summary") or {}).items() if k != "run"}
    return {**task.spec, "status": outcome["status"], "attempts": attempts, "error": errors[-1] if errors else None,
            "run_dir": f"runs/{task.name}", **{k: v for k, v in summary.items() if k not in task.spec}}


def _record_failure(task: RunTask, errors: list[str]) -> None:
    from chicken_traffic.sumo.metrics import write_summary

    task.out_dir.mkdir(parents=True, exist_ok=True)
    write_summary(task.out_dir / FAILURE_FILE, {"run": task.record, "attempts": len(errors), "errors": errors})


def run_sweep(spec: SweepSpec, out_dir: Path, jobs: int = 2, dask: str | None = None, progress: bool = True) -> SweepResult:
    """Run every task of ``plan(spec, out_dir)`` that is not finished (see :func:`finished_summary`).

    Ctrl-C or SIGTERM: queued runs are cancelled, runs in flight stop and write their partial
    outputs (recorded as ``incomplete``); the result has every run that finished before.
    """
    from tqdm import tqdm

    tasks = plan(spec, out_dir)
    outcomes: dict[int, dict[str, Any]] = {}
    for index, task in enumerate(tasks):
        summary = finished_summary(task)
        if summary is not None:
            outcomes[index] = _record(task, {"status": "complete", "summary": summary}, 0, [])
    errors: dict[int, list[str]] = {}
    interrupted = False
    bar = tqdm(total=len(tasks), initial=len(outcomes), unit="run", disable=not progress, desc=f"sweep {spec.scenario.name}")

    def show(refresh: bool = True) -> None:
        failed = sum(r["status"] == "failed" for r in outcomes.values())
        bar.set_postfix_str(f"done {len(outcomes) - failed}, failed {failed}, left {len(tasks) - len(outcomes)}", refresh=refresh)

    def settle(future: Future, index: int, pending: dict[Future, int], pool: Executor, retry: bool) -> None:
        outcome = _outcome(future)
        if outcome["status"] == "cancelled":
            return
        if outcome["status"] == "failed":
            errors.setdefault(index, []).append(outcome["error"])
            if retry and len(errors[index]) < ATTEMPTS:
                pending[pool.submit(execute, tasks[index])] = index
                return
            _record_failure(tasks[index], errors[index])
        outcomes[index] = _record(tasks[index], outcome, len(errors.get(index, [])) + (outcome["status"] != "failed"),
                                  errors.get(index, []))
        show(refresh=False)
        bar.update(1)

    show()
    with sigterm_as_interrupt(), bar, run_executor(jobs, dask) as pool:
        pending: dict[Future, int] = {}
        try:
            for index, task in enumerate(tasks):
                if index not in outcomes:
                    pending[pool.submit(execute, task)] = index
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    settle(future, pending.pop(future), pending, pool, retry=True)
        except KeyboardInterrupt:
            interrupted = True
            for future in pending:
                future.cancel()
            for future in _drain([f for f in pending if not f.cancelled()], local_pool=dask is None):
                settle(future, pending[future], pending, pool, retry=False)
    return SweepResult([outcomes[i] for i in sorted(outcomes)], len(tasks), interrupted)
