"""Scale of the SUMO adapter: the grid scenario (1,000s of concurrent agents), one seed, one process.

Measures, on the same traffic:
- plain SUMO: the same sumo command and route file, nothing but ``simulationStep`` (the floor);
- SUMO + subscriptions: the floor plus reading what the runner reads, with no Python work on it;
  and the same with vehicles observed by context subscriptions around junctions instead (libsumo);
- the runner with ``sumo-default`` vehicles (observation, pairing and recording, no commands);
- the runner with ``chicken`` vehicles and pedestrians (batch decisions and speed commands);
each through libsumo and through TraCI; and through libsumo a population run, chicken with every
agent drawing its own penalty (lognormal pedestrians around 3 s, vehicles around 100 s). Prints steps
per second, the real-time factor (simulated seconds per wall second) and the ratios. Plain SUMO steps
other traffic than the chicken run (there cars wait for people and people crowd the crossings), so the
target is measured inside one run: the chicken run's own work (observe, pair, decide, envelope, command,
record: ``summary.json``'s ``wall_seconds_<phase>``) at most 0.5x SUMO's own ``simulationStep`` in that
run (issue 26); the population run at most 1.2x the single-penalty chicken run.
Only the stepping loop is timed (SUMO's start-up and the output writing after it are not).

``--scale`` (issue 12): the 20x20 grid (``scenarios/grid20.toml``, 20,000 agents at once) through
libsumo, plain SUMO and the chicken runner with the safety envelope, each in a process of its own:
the real-time factor (target: faster than real time on one core while at least 20,000 agents are in),
the chicken run's phases against SUMO's step, and peak memory (the process's maximum resident set) per
1,000 peak agents.
"""

from __future__ import annotations

import argparse
import multiprocessing
import resource
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from chicken_traffic.sumo import backend, demand  # noqa: E402
from chicken_traffic.sumo.conflicts import build_conflict_map  # noqa: E402
from chicken_traffic.sumo.nets import resolve_net  # noqa: E402
from chicken_traffic.sumo.runner import PERSON_VARIABLES, PHASES, VEHICLE_VARIABLES, PhaseClock, Run, sumo_command, tc  # noqa: E402
from chicken_traffic.sumo.scenario import load_scenario  # noqa: E402

POPULATION = {"penalties.pedestrian_s": {"distribution": "lognormal", "median": 3.0, "sigma": 0.8},
              "penalties.vehicle_s": {"distribution": "lognormal", "median": 100.0, "sigma": 0.5}}


def plain_sumo(scenario, conflicts, out: Path, traci: bool, observe: bool = False, count_agents: bool = False,
               vehicle_contexts: bool = False):
    """Wall seconds of SUMO stepping through the scenario on its own.

    ``observe``: also make and read the runner's subscriptions (every vehicle, the people near
    crossings) and SUMO's collision list, with no Python work on them: what observing costs SUMO.
    ``vehicle_contexts``: with ``observe``, vehicles as people are, by context subscriptions around the
    junctions with crossings (radius the junction's plus the vehicles' lookahead), instead of one
    subscription per vehicle: the bulk path the city-scale issue asks to measure.
    ``count_agents``: return (wall, the agent counts once a simulated second, the wall clock at each).
    """
    out.mkdir(parents=True, exist_ok=True)
    routes = out / "routes.rou.xml"
    demand.write_routes(scenario, conflicts, routes, pedestrian_ignores_vehicles=True)
    sim = backend.simulator(traci)
    sim.start(sumo_command(resolve_net(scenario["net"]), routes, out, scenario, gui=False))
    steps = int(round(scenario["duration_s"] / scenario["step_length_s"]))
    if observe:
        sim.simulation.subscribe([tc.VAR_DEPARTED_VEHICLES_IDS])
        reach = scenario["lookahead_s"] * scenario["pedestrians"]["speed_mps"]
        vehicle_reach = scenario["lookahead_s"] * scenario["vehicles"]["speed_mps"]
        for junction_id, (_, _, radius) in conflicts.junctions.items():
            sim.junction.subscribeContext(junction_id, tc.CMD_GET_PERSON_VARIABLE, radius + reach, PERSON_VARIABLES)
            if vehicle_contexts:
                sim.junction.subscribeContext(junction_id, tc.CMD_GET_VEHICLE_VARIABLE, radius + vehicle_reach, VEHICLE_VARIABLES)
    started, walking, every = time.perf_counter(), 0, max(1, round(1.0 / scenario["step_length_s"]))
    counts = _TimedCounts()
    for step in range(1, steps + 1):
        sim.simulationStep()
        if count_agents:  # as the runner counts: person.getIDCount also counts people loaded but not departed
            walking += sim.simulation.getDepartedPersonNumber() - sim.simulation.getArrivedPersonNumber()
            if step % every == 0:
                counts.append(sim.vehicle.getIDCount() + walking)
        if observe and not vehicle_contexts:
            for vehicle_id in sim.simulation.getSubscriptionResults().get(tc.VAR_DEPARTED_VEHICLES_IDS, ()):
                sim.vehicle.subscribe(vehicle_id, VEHICLE_VARIABLES)
            sim.vehicle.getAllSubscriptionResults()
        if observe:
            sim.junction.getAllContextSubscriptionResults()
            sim.simulation.getCollisions()
    wall = time.perf_counter() - started
    sim.close()
    return (wall, counts, counts.walls) if count_agents else wall


class _TimedCounts(list):
    """Agent counts taken once a simulated second, each with the wall clock when it was taken and, in a
    runner run, the seconds SUMO's own step had taken by then (the run's ``PhaseClock``)."""

    def __init__(self, clock: PhaseClock | None = None) -> None:
        super().__init__()
        self.walls: list[float] = []
        self.steps: list[float] = []
        self._clock = clock

    def append(self, count: int) -> None:
        super().append(count)
        self.walls.append(time.perf_counter())
        self.steps.append(self._clock.seconds["sumo_step"] if self._clock else 0.0)


OWN_WORK_TARGET = 0.5
"""The runner's own work (every phase but SUMO's step) at most this times SUMO's step (issue 26)."""


def phase_table(summary: dict) -> float:
    """Print where a runner run's stepping loop went (``summary.json``'s ``wall_seconds_<phase>``) and
    return the runner's own work over SUMO's step."""
    step = summary["wall_seconds_sumo_step"]
    own = summary["wall_seconds"] - step
    print(f"{'phase':10s}  {'wall s':>7s}  {'share':>6s}  {'x SUMO step':>11s}")
    for phase in PHASES:
        seconds = summary[f"wall_seconds_{phase}"]
        print(f"{phase:10s}  {seconds:7.2f}  {seconds / summary['wall_seconds']:6.1%}  {seconds / step:11.2f}")
    ratio = own / step
    print(f"runner's own work / SUMO's step: {ratio:.2f}x ({own:.2f} s against {step:.2f} s; target <= {OWN_WORK_TARGET}x: "
          f"{'met' if ratio <= OWN_WORK_TARGET else 'not met'})")
    return ratio


LOADED_AGENTS = 20_000
"""The city-scale target: faster than real time while at least this many agents are in."""


def _loaded_real_time(counts: list[int], walls: list[float]) -> tuple[int, float]:
    """(simulated seconds with at least LOADED_AGENTS agents, their real-time factor): each second's
    wall time is the clock between its count and the one before."""
    loaded = [walls[i] - walls[i - 1] for i in range(1, len(counts)) if counts[i] >= LOADED_AGENTS]
    return len(loaded), (len(loaded) / sum(loaded) if loaded else float("nan"))


def _scale_child(scenario_path: Path, duration: float, kind: str, out: Path, results) -> None:
    scenario = load_scenario(scenario_path).with_overrides(duration_s=duration)
    if kind == "plain SUMO":
        wall, counts, walls = plain_sumo(scenario, build_conflict_map(resolve_net(scenario["net"])), out, traci=False, count_agents=True)
    else:
        run = Run(scenario, "chicken", "chicken", out, progress=True)
        run.agent_counts = counts = _TimedCounts(run.clock)
        summary = run.execute()
        wall, walls = summary["wall_seconds"], counts.walls
        loaded, sumo_factor = _loaded_real_time(counts, counts.steps)
        # the bound on any runner of this traffic: SUMO's own step alone, in the seconds with >= LOADED_AGENTS
        print(f"SUMO's simulationStep inside the chicken run: {summary['wall_seconds_sumo_step']:.1f} s of {wall:.1f}; "
              f"alone it runs {sumo_factor:.2f}x real time over the {loaded} s with >= {LOADED_AGENTS:,} agents")
        phase_table(summary)
    results.put((kind, wall, max(counts, default=0), *_loaded_real_time(counts, walls),
                 resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024))


def scale(scenario_path: Path, duration: float) -> int:
    """Plain SUMO and the chicken runner on the city-scale grid, each in a fresh process (its own peak memory)."""
    context = multiprocessing.get_context("spawn")
    results = context.Queue()
    rows = []
    with tempfile.TemporaryDirectory() as scratch:
        for kind in ("plain SUMO", "runner, chicken + envelope"):
            child = context.Process(target=_scale_child, args=(scenario_path, duration, kind, Path(scratch) / kind.split(",")[0], results))
            child.start()
            rows.append(results.get())
            child.join()
    print(f"{scenario_path.stem}: {duration:g} s simulated, one core each, SUMO {backend.version()}")
    print(f"{'run':28s}  {'wall s':>7s}  {'real-time x':>11s}  {'peak agents':>11s}  {f's >= {LOADED_AGENTS:,}':>10s}  "
          f"{'real-time x there':>17s}  {'peak MB':>8s}  {'MB / 1,000 agents':>17s}")
    for kind, wall, peak, loaded, loaded_factor, megabytes in rows:
        print(f"{kind:28s}  {wall:7.1f}  {duration / wall:11.2f}  {peak:11d}  {loaded:10d}  {loaded_factor:17.2f}  "
              f"{megabytes:8.0f}  {megabytes / peak * 1000:17.1f}")
    plain_wall, chicken_wall, chicken_loaded = rows[0][1], rows[1][1], rows[1][4]
    print(f"chicken / plain SUMO: {chicken_wall / plain_wall:.2f}x; chicken real-time factor with >= {LOADED_AGENTS:,} agents "
          f"{chicken_loaded:.2f} (target > 1: {'met' if chicken_loaded > 1 else 'not met'})")
    return 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", type=Path, default=ROOT / "scenarios" / "grid.toml")
    parser.add_argument("--duration", type=float, default=600.0, help="simulated seconds (default 600)")
    parser.add_argument("--no-traci", action="store_true", help="skip the TraCI runs")
    parser.add_argument("--scale", action="store_true", help="the city-scale run instead (scenarios/grid20.toml unless --scenario)")
    args = parser.parse_args()
    if args.scale:
        scenario_path = args.scenario if args.scenario != parser.get_default("scenario") else ROOT / "scenarios" / "grid20.toml"
        return scale(scenario_path, args.duration)
    scenario = load_scenario(args.scenario).with_overrides(duration_s=args.duration)
    conflicts = build_conflict_map(resolve_net(scenario["net"]))
    steps = int(round(scenario["duration_s"] / scenario["step_length_s"]))
    interfaces = ["libsumo"] if args.no_traci else ["libsumo", "traci"]
    walls: dict[tuple[str, str], float] = {}
    summaries: dict[tuple[str, str], dict] = {}
    agents = None
    with tempfile.TemporaryDirectory() as scratch:
        for interface in interfaces:
            traci = interface == "traci"
            walls[interface, "plain SUMO"] = plain_sumo(scenario, conflicts, Path(scratch) / f"plain-{interface}", traci)
            walls[interface, "SUMO + subscriptions"] = plain_sumo(scenario, conflicts, Path(scratch) / f"observed-{interface}",
                                                                  traci, observe=True)
            if not traci:
                walls[interface, "SUMO + vehicle contexts"] = plain_sumo(scenario, conflicts, Path(scratch) / "contexts", traci,
                                                                         observe=True, vehicle_contexts=True)
            runs = [("sumo-default", scenario), ("chicken", scenario)]
            if not traci:
                runs.append(("chicken, population", scenario.with_overrides(**POPULATION)))
            for name, setup in runs:
                policy = name.split(",")[0]
                run = Run(setup, policy, "chicken", Path(scratch) / f"{policy}-{interface}-{len(walls)}", progress=False,
                          conflicts=conflicts, traci=traci)
                summary = run.execute()
                walls[interface, f"runner, {name}"] = summary["wall_seconds"]
                summaries[interface, name] = summary
                agents = agents or summary
            print(f"{interface}: done", file=sys.stderr)
    print(f"{scenario.name}: {steps} steps of {scenario['step_length_s']:g} s, seed {scenario['seed']}, "
          f"agents mean {agents['mean_agents']:.0f}, peak {agents['peak_agents']}, SUMO {backend.version()}")
    print(f"{'interface':9s}  {'run':24s}  {'wall s':>7s}  {'steps/s':>8s}  {'real-time x':>11s}  {'vs plain':>8s}")
    for (interface, name), wall in walls.items():
        ratio = wall / walls[interface, "plain SUMO"]
        print(f"{interface:9s}  {name:24s}  {wall:7.2f}  {steps / wall:8.1f}  {scenario['duration_s'] / wall:11.1f}  {ratio:7.2f}x")
    inside = summaries["libsumo", "chicken"]["wall_seconds_sumo_step"]
    print(f"SUMO's simulationStep inside the chicken run (libsumo): {inside:.2f} s of {walls['libsumo', 'runner, chicken']:.2f}, "
          f"{inside / walls['libsumo', 'plain SUMO']:.2f}x plain SUMO's whole run (it steps different traffic: cars wait for people)")
    print("the chicken run (libsumo), phase by phase:")
    phase_table(summaries["libsumo", "chicken"])
    chicken = walls["libsumo", "runner, chicken"] / walls["libsumo", "plain SUMO"]
    print(f"chicken / plain SUMO (libsumo): {chicken:.2f}x")
    population = walls["libsumo", "runner, chicken, population"] / walls["libsumo", "runner, chicken"]
    print(f"population / single penalty (libsumo): {population:.2f}x  (target <= 1.2x: {'met' if population <= 1.2 else 'not met'})")
    if not args.no_traci:
        for name in ("plain SUMO", "runner, chicken"):
            print(f"TraCI / libsumo, {name}: {walls['traci', name] / walls['libsumo', name]:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
