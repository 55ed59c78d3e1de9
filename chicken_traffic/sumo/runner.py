"""One SUMO run through libsumo (TraCI with sumo-gui): pairs, batch decisions, speeds, records.

Each decision step (every ``decision_period_s``):

1. read every vehicle (one subscription each) and the people near crossings (one context
   subscription per junction with crossings);
2. pair each vehicle with the pedestrians heading for a crossing its route crosses at the next
   junction, both within ``lookahead_s`` at FAST speed of the conflict point (``pairing``);
3. read each pair's right of way (the crossing's entry links; a signal's state now): where vehicles
   have it, a person off the crossing who shows no intent to step on yields (``_right_of_way``);
4. decide all live pairs (both still before the conflict point, the person not yielding) with one
   batched ``decide_distances`` call of the vehicle controller and one of the pedestrian controller;
5. under the safety envelope (``safety = "envelope"``, chicken vehicles), cap every tracked pair's
   command (``envelope``), braking no harder than the vType's ``decel`` but in an emergency, and keep
   clear of a crossing it could not leave (``envelope.keep_clear``): a stuck leader leaves no room beyond
   it, or SUMO's link state would hold the car on it inside the junction;
6. command speeds (the policy's registry entry says whether it commands at all: ``sumo-default``
   never touches a vehicle): a vehicle or pedestrian in several pairs takes the slowest of its
   commands (``chicken_traffic.safety.slowest_per_agent``); the command is held until the next step;
7. record decisions, interactions (separation, near misses, SUMO's collision reports, envelope
   states, whether the person kept to the envelope's assumption or took a right of way not theirs).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from chicken_traffic.controller import FAST, SLOW, ChickenController, agent_controllers
from chicken_traffic.errors import ChickenInputError
from chicken_traffic.penalties import draw_penalty, is_distribution, typical
from chicken_traffic.safety import (BRAKE, COMMITTED, EMERGENCY, EnvelopeDecision, breaks_assumption, slowest_per_agent,
                                    walked_into_standing_vehicle)
from chicken_traffic.sumo import backend, demand, envelope, metrics, policies
from chicken_traffic.sumo.conflicts import ConflictMap, build_conflict_map
from chicken_traffic.sumo.nets import resolve_net
from chicken_traffic.sumo.pairing import PairFinder, Person, Vehicle
from chicken_traffic.sumo.scenario import PEDESTRIAN_POLICIES, VEHICLE_POLICIES, Scenario, pass_time

import traci.constants as tc

PERSON_VARIABLES = [tc.VAR_ROAD_ID, tc.VAR_POSITION, tc.VAR_SPEED, tc.VAR_ANGLE, tc.VAR_NEXT_EDGE]
VEHICLE_VARIABLES = [tc.VAR_LANE_ID, tc.VAR_LANEPOSITION, tc.VAR_ROUTE_INDEX, tc.VAR_SPEED, tc.VAR_POSITION, tc.VAR_ANGLE,
                     tc.VAR_ALLOWED_SPEED]

STUCK_SPEED_MPS = 1.0
"""A leader slower than this is stuck (Autoware crosswalk's ``stuck_vehicle_velocity``): no entering
a crossing it leaves no room beyond."""
MOVING_SPEED_MPS = 0.5
"""A contact in SUMO's collision output with the vehicle at least this fast is one with a moving vehicle
(and, with the person this fast, a person walking into the car)."""
PHASES = ("sumo_step", "observe", "pair", "decide", "envelope", "command", "record")
"""Where a run's wall time goes (``summary.json``'s ``wall_seconds_<phase>``): SUMO's own
``simulationStep``; reading SUMO (subscriptions, departures, collisions); pairing and right of way; the
games; the envelope and keep-clear; sending commands; recording."""
SHOWN_SLOW_FRACTION = 0.75
"""An agent that does not play chicken "shows" SLOW when slower than this share of its desired speed."""


class PhaseClock:
    """Wall seconds spent in each of :data:`PHASES`, by laps of ``time.perf_counter``."""

    def __init__(self) -> None:
        self.seconds = dict.fromkeys(PHASES, 0.0)
        self._last = time.perf_counter()

    def start(self) -> None:
        self._last = time.perf_counter()

    def lap(self, phase: str) -> None:
        """Count the time since the last lap (or start) to ``phase``."""
        now = time.perf_counter()
        self.seconds[phase] += now - self._last
        self._last = now


def controllers(scenario: Scenario) -> tuple[ChickenController, ChickenController]:
    """The vehicle-role and pedestrian-role controllers, seeded from the scenario seed."""
    vehicle_seed, pedestrian_seed, _ = (int(s.generate_state(1)[0]) for s in np.random.SeedSequence(scenario["seed"]).spawn(3))
    penalties = scenario["penalties"]
    return agent_controllers(
        typical(penalties["vehicle_s"]), typical(penalties["pedestrian_s"]), beliefs=penalties["beliefs"],
        vehicle_seed=vehicle_seed, pedestrian_seed=pedestrian_seed,
        vehicle_fast_speed=scenario["vehicles"]["speed_mps"], pedestrian_fast_speed=scenario["pedestrians"]["speed_mps"],
        vehicle_box=scenario["boxes"]["vehicle_m"], pedestrian_box=scenario["boxes"]["pedestrian_m"],
        pass_time=pass_time(scenario.config),
    )


def sumo_command(net: Path, routes: Path, out_dir: Path, scenario: Scenario, gui: bool, compressed: bool = False) -> list[str]:
    """The sumo (or sumo-gui) command line of a run (``compressed``: SUMO writes its outputs gzipped)."""
    name = lambda file: str(out_dir / metrics.output_name(file, compressed))
    return [
        backend.binary("sumo-gui" if gui else "sumo"), "-n", str(net), "-r", str(routes),
        "--step-length", f"{scenario['step_length_s']:g}", "--end", f"{scenario['duration_s']:g}",
        "--seed", str(scenario["seed"]), "--collision.action", "warn", "--collision.check-junctions", "true",
        "--collision.mingap-factor", "0", "--collision-output", name("collisions.xml"),
        "--pedestrian.striping.dawdling", "0", "--time-to-teleport", "-1", "--no-step-log", "true",
        "--no-warnings", "true", "--tripinfo-output", name("tripinfo.xml"),
        "--tripinfo-output.write-unfinished", "true", "--tripinfo-output.write-undeparted", "true",
        "--ignore-route-errors", "true",
        *(["--start", "--quit-on-end"] if gui else []),
    ]


class Run:
    """A prepared run: call :meth:`execute` once."""

    def __init__(self, scenario: Scenario, policy: str, pedestrian_policy: str, out_dir: Path, gui: bool = False,
                 progress: bool = True, conflicts: ConflictMap | None = None, traci: bool = False,
                 decisions: bool = True, compressed: bool = False) -> None:
        if policy not in VEHICLE_POLICIES:
            raise ChickenInputError(f"vehicle policy {policy!r} is not one of {', '.join(VEHICLE_POLICIES)}")
        if pedestrian_policy not in PEDESTRIAN_POLICIES:
            raise ChickenInputError(f"pedestrian policy {pedestrian_policy!r} is not one of {', '.join(PEDESTRIAN_POLICIES)}")
        self.scenario, self.policy, self.pedestrian_policy = scenario, policy, pedestrian_policy
        self.out_dir, self.gui, self.progress, self.decisions = Path(out_dir), gui, progress, decisions
        self.compressed = compressed
        self.traci = traci or gui  # sumo-gui needs TraCI's socket; libsumo otherwise (faster)
        self.net = resolve_net(scenario["net"])
        self.conflicts = conflicts or build_conflict_map(self.net)
        self.pair_finder = PairFinder(self.conflicts, scenario)
        self.vehicle_controller, self.pedestrian_controller = controllers(scenario)
        self.vehicles: dict[str, Vehicle] = {}
        self.persons: dict[str, Person] = {}
        self.controlled_ids: set[str] = set()
        self.sumo_collisions: set[tuple[str, str]] = set()
        """Every (vehicle, person) pair SUMO has reported in contact."""
        self.moving_contacts: set[tuple[str, str]] = set()
        """Those SUMO reported at least once with the vehicle moving (``colliderSpeed`` >= :data:`MOVING_SPEED_MPS`)."""
        self._new_contacts: dict[tuple[str, str], float] = {}
        """Pairs SUMO reported in contact for the first time since the last decision step, and the person's
        speed SUMO reported then (``victimSpeed``: walking into the car, or standing)."""
        self.untracked_contacts = 0
        """SUMO contacts with no tracked interaction to hold them (counted as the vehicle's fault)."""
        self.vehicle_collisions: set[tuple[str, str]] = set()
        self.departed = {"vehicles": 0, "pedestrians": 0}
        self.walking = 0
        """People departed and not arrived: ``person.getIDCount`` also counts those SUMO has loaded
        (up to ``--route-steps``, 200 s, ahead) that have not departed yet."""
        self.clock = PhaseClock()
        """Where the stepping loop's wall time goes (:data:`PHASES`)."""
        self.agent_counts: list[int] = []
        """Vehicles plus walking people in the simulation, once a simulated second."""
        self.vehicle_policy = policies.VEHICLE_POLICIES[policy]
        self.enveloped = scenario["safety"] == "envelope" and self.vehicle_policy.plays_chicken
        """The safety envelope caps this run's policy vehicles (chicken_traffic.safety)."""
        self._commanded: dict[str, int] = {}
        """Vehicles whose speed the policy sets (SUMO's own driving is switched off for them), and their speed mode."""
        self._held_lanes: set[str] = set()
        """Policy vehicles held in their lanes (no lane changes of their own) near people at a crossing."""
        self._slowed: dict[str, float] = {}
        """Chicken pedestrians walking below FAST, and at what speed."""
        self._vehicle_results: dict[str, dict[int, Any]] = {}
        """This decision step's vehicle subscriptions: the vehicles present, and their state."""
        self._last_speeds: dict[str, float] = {}
        """The paired vehicles' speeds (m/s) at the last decision step (did a car in contact stand already?)."""
        self._standing_since: dict[str, float] = {}
        """Paired vehicles standing still, and since when (simulated s)."""
        self._appeared: set[str] = set()
        """People SUMO inserted since the last decision step (a person can depart next to a crossing)."""
        self._own_penalties: dict[str, dict[str, float]] = {"vehicle": {}, "pedestrian": {}}
        """Each agent's own crash penalty (s), drawn once (``chicken_traffic.penalties``)."""
        self._vias: dict[str, tuple[str, str]] = {}
        """vehicle -> (the lane it was on, the first internal lane of its way on from there) (``_via``)."""
        self._lane_lengths: dict[str, float] = {}
        """Lane lengths SUMO reported (m), read once each."""
        self._signals = self.conflicts.signals()
        """The traffic lights whose state says who has the right of way on a crossing."""
        ways = scenario["right_of_way"]
        self._takes_cost = ways["mode"] == "net" and ways["taking_cost_s"] > 0 and scenario["penalties"]["beliefs"] == "own"
        """A pedestrian's game where vehicles have the right of way is played with ``taking_cost_s`` more
        (with ``beliefs = "own"``: each plays its own symmetric game; a shared game keeps the config's)."""

    # -- set-up -----------------------------------------------------------------------------
    def _start(self) -> Any:
        """Write the routes, start SUMO and subscribe; returns the simulator (libsumo or traci)."""
        self.out_dir.mkdir(parents=True, exist_ok=True)
        routes = self.out_dir / metrics.output_name("routes.rou.xml", self.compressed)
        ignores = self.pedestrian_policy in ("chicken", "assertive")
        self.controlled_ids = demand.write_routes(self.scenario, self.conflicts, routes, pedestrian_ignores_vehicles=ignores)
        sim = backend.simulator(self.traci)
        try:
            try:
                with backend.native_stderr(self.out_dir / "sumo-errors.log"):
                    sim.start(sumo_command(self.net, routes, self.out_dir, self.scenario, self.gui, self.compressed))
            except Exception as exc:  # libsumo and traci raise their own types; all mean SUMO refused the input
                raise ChickenInputError(f"SUMO could not start the scenario: {self._sumo_error(exc)}") from None
            sim.simulation.subscribe([tc.VAR_DEPARTED_VEHICLES_IDS, tc.VAR_DEPARTED_PERSONS_IDS,
                                      tc.VAR_ARRIVED_VEHICLES_IDS, tc.VAR_ARRIVED_PERSONS_IDS])
            # Only people near a crossing can be in a game: one context subscription per junction with
            # crossings instead of one subscription per person (most of a city's walkers are elsewhere).
            reach = self.scenario["lookahead_s"] * self.scenario["pedestrians"]["speed_mps"]
            for junction_id, (_, _, radius) in self.conflicts.junctions.items():
                sim.junction.subscribeContext(junction_id, tc.CMD_GET_PERSON_VARIABLE, radius + reach, PERSON_VARIABLES)
        except BaseException:  # a Ctrl-C as SUMO came up: close it, so that what it wrote is whole XML
            _close_quietly(sim)
            raise
        return sim

    def _sumo_error(self, exc: Exception) -> str:
        """SUMO's own last error line (from its error log), else the exception's text."""
        log = self.out_dir / "sumo-errors.log"
        lines = [line for line in log.read_text().splitlines() if line.strip()] if log.exists() else []
        errors = [line for line in lines if line.startswith("Error")]
        return (errors or lines or [str(exc)])[-1]

    def _on_departures(self, sim: Any, results: dict[int, Any]) -> None:
        """Subscribe to new agents (and read their routes once); forget arrived ones."""
        for vehicle_id in results.get(tc.VAR_ARRIVED_VEHICLES_IDS, ()):
            self.vehicles.pop(vehicle_id, None)
            self._vias.pop(vehicle_id, None)
            self._commanded.pop(vehicle_id, None)
        arrived = results.get(tc.VAR_ARRIVED_PERSONS_IDS, ())
        for person_id in arrived:
            self.persons.pop(person_id, None)
            self._slowed.pop(person_id, None)
        for vehicle_id in results.get(tc.VAR_DEPARTED_VEHICLES_IDS, ()):
            sim.vehicle.subscribe(vehicle_id, VEHICLE_VARIABLES)
            self.departed["vehicles"] += 1
            self.vehicles[vehicle_id] = Vehicle(tuple(sim.vehicle.getRoute(vehicle_id)), vehicle_id in self.controlled_ids)
        appeared = results.get(tc.VAR_DEPARTED_PERSONS_IDS, ())
        self.departed["pedestrians"] += len(appeared)
        self.walking += len(appeared) - len(arrived)
        self._appeared.update(appeared)

    def _people_near_crossings(self, sim: Any) -> dict[str, dict[int, Any]]:
        """Every person within reach of a crossing (merged over junctions); routes read on first sight."""
        people: dict[str, dict[int, Any]] = {}
        for nearby in sim.junction.getAllContextSubscriptionResults().values():
            people.update(nearby)
        for person_id in people:
            if person_id not in self.persons:
                self.persons[person_id] = Person(tuple(sim.person.getEdges(person_id)))
        return people

    # -- commands ---------------------------------------------------------------------------
    def _vehicle_commands(self, sim: Any, pairs: dict[str, np.ndarray], live: np.ndarray,
                          decision) -> tuple[np.ndarray, EnvelopeDecision | None]:
        """Each pair's vehicle command (NaN: none) and, under the envelope, its decision.

        The policy commands its vehicles' live pairs; under the envelope every pair of a chicken
        vehicle is capped (pairs without a game at the desired speed), so that a person still in the
        band after the game is over is seen too. A policy without commands returns at once.
        """
        command = np.full(len(live), np.nan)
        policy = self.vehicle_policy
        if not policy.commands:
            return command, None
        controlled = pairs["vehicle_controlled"]
        game = controlled & live
        if game.any():
            command[game] = policy.rule(pairs, decision.speed_multiplier, self.scenario)[game]
        if not self.enveloped:
            return command, None
        target = np.where(game, command, pairs["vehicle_desired"])
        credit, can_clear = self._leader_room(sim, pairs, controlled)
        if self.scenario["envelope"]["keep_clear"] == "junction":
            can_clear = can_clear & ~self._held_in_junction(sim, pairs, controlled)
        decided = envelope.pair_envelope(pairs, target, self.scenario, credit, can_clear)
        reachable = envelope.reachable_speed(decided, pairs["vehicle_speed"], self.scenario)
        capped = envelope.keep_clear(pairs, reachable, can_clear, self.scenario)
        return np.where(controlled, capped, np.nan), decided

    def _leader_room(self, sim: Any, pairs: dict[str, np.ndarray], controlled: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For each pair: the acceleration (m/s^2) its vehicle may count on to clear first (its own,
        unless a leader is within the zone plus ``envelope.leader_gap_m``: a queue holds it back), and
        whether it can clear the zone at all: not behind a stuck leader (slower than
        :data:`STUCK_SPEED_MPS`, as Autoware's crosswalk module) that leaves no room beyond the zone,
        where a car would come to stand on the crossing."""
        distance, clear = envelope.zone(pairs, self.scenario)
        needed = distance + clear
        # each vehicle looks as far as its farthest pair needs (a leader beyond that changes none of its pairs)
        reach: dict[str, float] = {}
        for vehicle_id, length in zip(pairs["vehicle"][controlled].tolist(), needed[controlled].tolist()):
            reach[vehicle_id] = max(length, reach.get(vehicle_id, 0.0))
        leaders: dict[str, tuple[float, float]] = {}
        for vehicle_id, length in reach.items():
            leader = sim.vehicle.getLeader(vehicle_id, length + self.scenario["envelope"]["leader_gap_m"])
            if leader and leader[0]:  # no leader: None or ("", -1)
                state = self._vehicle_results.get(leader[0])
                leaders[vehicle_id] = (leader[1], state[tc.VAR_SPEED] if state else 0.0)
        none = (np.inf, np.inf)
        gap, speed = np.array([leaders.get(v, none) for v in pairs["vehicle"].tolist()], dtype=float).reshape(-1, 2).T
        credit = np.where(gap > needed + self.scenario["envelope"]["leader_gap_m"], self.scenario["vehicles"]["accel_mps2"], 0.0)
        return credit, (gap >= needed) | (speed >= STUCK_SPEED_MPS)

    def _held_in_junction(self, sim: Any, pairs: dict[str, np.ndarray], controlled: np.ndarray) -> np.ndarray:
        """For each pair: SUMO's link state will hold its vehicle, not yet in the junction ahead, inside it
        with its body on the pair's zone. A turn that yields within a junction (SUMO's internal junction)
        waits where its first internal lane ends while the link on from there is closed, or has a foe it
        must let pass, now (``lane.getLinks``); on a small junction its body then stands on the crossing it
        entered over, in front of walkers. Such a car waits before the crossing instead (``keep_clear``)."""
        distance, clear = envelope.zone(pairs, self.scenario)
        stop_ahead: dict[str, float] = {}  # vehicle -> distance (m) from its front to the internal stop it would wait at
        inner_links: dict[str, tuple] = {}
        for vehicle_id in set(pairs["vehicle"][controlled].tolist()):
            state = self._vehicle_results[vehicle_id]
            lane = state[tc.VAR_LANE_ID]
            via = self._via(sim, vehicle_id, lane)
            if not via:
                continue
            if via not in inner_links:
                inner_links[via] = tuple(link for link in sim.lane.getLinks(via) if link[4])  # on to a second internal lane
            if any(not is_open or (has_foe and not priority) for _, priority, is_open, has_foe, *_ in inner_links[via]):
                stop_ahead[vehicle_id] = self._lane_length(sim, lane) - state[tc.VAR_LANEPOSITION] + self._lane_length(sim, via)
        front = np.array([stop_ahead.get(v, np.nan) for v in pairs["vehicle"].tolist()], dtype=float)
        return (distance < front) & (front < distance + clear)  # NaN (no stop ahead): False

    def _via(self, sim: Any, vehicle_id: str, lane: str) -> str:
        """The first internal lane of the vehicle's way through the junction at the end of ``lane`` ("" in a
        junction already, or none): read once per vehicle and lane it is on (routes do not change in a run)."""
        known = self._vias.get(vehicle_id)
        if known is None or known[0] != lane:
            links = [] if lane.startswith(":") else sim.vehicle.getNextLinks(vehicle_id)
            known = self._vias[vehicle_id] = (lane, links[0][4] if links else "")  # (lane, priority, open, foe, via, ...)
        return known[1]

    def _lane_length(self, sim: Any, lane: str) -> float:
        if lane not in self._lane_lengths:
            self._lane_lengths[lane] = sim.lane.getLength(lane)
        return self._lane_lengths[lane]

    def _command_vehicles(self, sim: Any, pairs: dict[str, np.ndarray], command: np.ndarray, decided: EnvelopeDecision | None) -> None:
        """Each vehicle takes the slowest of its pairs' commands (``safety.slowest_per_agent``: under the
        envelope, a committed vehicle clears) in its speed mode; vehicles without one are given back to SUMO."""
        vehicles = pairs["vehicle"]
        if decided is None:
            per_vehicle = slowest_per_agent(vehicles, command)
        else:
            per_vehicle = slowest_per_agent(vehicles, command, decided.state == COMMITTED, decided.pedestrian_inside)
        modes = self._speed_modes(pairs, per_vehicle)
        for vehicle_id, speed in per_vehicle.items():
            if self._commanded.get(vehicle_id) != modes[vehicle_id]:
                sim.vehicle.setSpeedMode(vehicle_id, modes[vehicle_id])
                self._commanded[vehicle_id] = modes[vehicle_id]
            sim.vehicle.setSpeed(vehicle_id, speed)
        for vehicle_id in [v for v in self._commanded if v not in per_vehicle]:  # no conflict ahead: SUMO drives again
            del self._commanded[vehicle_id]
            if vehicle_id in self._vehicle_results:
                sim.vehicle.setSpeed(vehicle_id, -1)
                sim.vehicle.setSpeedMode(vehicle_id, policies.SPEED_MODE_SUMO)
        if self.enveloped:
            self._lane_changes(sim)

    def _lane_changes(self, sim: Any) -> None:
        """Under the envelope, a policy vehicle makes no lane change of its own while a crossing on its
        way has people near it (``PairFinder.near_people``), whether or not they are paired with it yet:
        a person just past its lane's band may be in the next lane's (``LANE_CHANGE_MODE_NEAR_PEOPLE``).
        Elsewhere it changes lanes as SUMO's own vehicles do."""
        near = {v for v in self.pair_finder.near_people if self.vehicles[v].controlled}
        for vehicle_id in near - self._held_lanes:
            sim.vehicle.setLaneChangeMode(vehicle_id, policies.LANE_CHANGE_MODE_NEAR_PEOPLE)
        for vehicle_id in self._held_lanes - near:
            if vehicle_id in self._vehicle_results:
                sim.vehicle.setLaneChangeMode(vehicle_id, policies.LANE_CHANGE_MODE_SUMO)
        self._held_lanes = near

    def _speed_modes(self, pairs: dict[str, np.ndarray], vehicles: dict[str, float]) -> dict[str, int]:
        """The speed mode of each commanded vehicle: the policy's, or under the envelope 51 where all its
        crossings are mid-block and 27 where one is at a junction of vehicle streams."""
        if not self.enveloped:
            return {vehicle_id: self.vehicle_policy.speed_mode for vehicle_id in vehicles}
        mid_block, junction = self.conflicts.mid_block, self.conflicts.crossing_junction
        at_junction = {v for v, c in zip(pairs["vehicle"].tolist(), pairs["crossing"].tolist()) if junction[c] not in mid_block}
        return {vehicle_id: policies.SPEED_MODE_ENVELOPE_JUNCTION if vehicle_id in at_junction else policies.SPEED_MODE_ENVELOPE
                for vehicle_id in vehicles}

    def _standing_times(self, pairs: dict[str, np.ndarray], now: float) -> np.ndarray:
        """How long (s) each pair's vehicle has stood (slower than ``STOPPED_SPEED_MPS``), 0 if moving.

        Only paired vehicles are kept: one that drives off or leaves every pair starts again at 0.
        """
        previous, current, times = self._standing_since, {}, []
        for vehicle_id, speed in zip(pairs["vehicle"].tolist(), pairs["vehicle_speed"].tolist()):
            if speed < policies.STOPPED_SPEED_MPS:
                times.append(now - current.setdefault(vehicle_id, previous.get(vehicle_id, now)))
            else:
                times.append(0.0)
        self._standing_since = current
        return np.array(times)

    def _pedestrian_commands(self, sim: Any, pairs: dict[str, np.ndarray], live: np.ndarray, decision) -> np.ndarray:
        """Chicken pedestrians walk at FAST or half of it; returns each pair's pedestrian command."""
        command = np.full(len(live), np.nan)
        speed = self.scenario["pedestrians"]["speed_mps"]
        if self.pedestrian_policy == "chicken" and live.any():
            command[live] = policies.modulated_speed(np.full(len(live), speed), decision.speed_multiplier)[live]
        per_person = slowest_per_agent(pairs["person"], command)
        for person_id in [*per_person, *(p for p in self._slowed if p not in per_person)]:
            wanted = per_person.get(person_id, speed)  # back to FAST once out of every game
            if wanted != self._slowed.get(person_id, speed) and person_id in self.persons:  # not arrived
                sim.person.setSpeed(person_id, float(wanted))
            if wanted < speed:
                self._slowed[person_id] = wanted
            else:
                self._slowed.pop(person_id, None)
        return command

    # -- one decision step ------------------------------------------------------------------
    def _decide(self, sim: Any, now: float, recorder: metrics.Recorder) -> None:
        clock = self.clock
        vehicle_results = sim.vehicle.getAllSubscriptionResults()
        person_results = self._people_near_crossings(sim)
        self._vehicle_results = vehicle_results
        clock.lap("observe")
        pairs = self.pair_finder.pairs(vehicle_results, person_results, self.vehicles, self.persons)
        if not pairs:
            self._standing_since = {}
            clock.lap("pair")
            self._command_vehicles(sim, {"vehicle": np.zeros(0, object), "crossing": np.zeros(0, object)}, np.zeros(0), None)
            self._pedestrian_commands(sim, {"person": np.zeros(0, object)}, np.zeros(0, bool), None)
            clock.lap("command")
            self._attribute_contacts([], [], [])
            self._last_speeds, self._appeared = {}, set()
            recorder.close_unseen(now)
            clock.lap("record")
            return
        # the policy drives this pair's vehicle (a share of a scenario's vehicles may be SUMO's own)
        pairs["vehicle_controlled"] = np.array([self.vehicles[v].controlled for v in pairs["vehicle"].tolist()], dtype=bool)
        if self.vehicle_policy.needs_standing_time:
            pairs["vehicle_stopped_s"] = self._standing_times(pairs, now)
        self._right_of_way(sim, pairs)
        clock.lap("pair")
        dv, dp = pairs["vehicle_distance"], pairs["pedestrian_distance"]
        live = (dv > 0) & (dp > 0) & ~pairs["pedestrian_yields"]  # one who waits for the vehicle plays no game
        safe = lambda d: np.where(live, np.maximum(d, 0.0), np.nan)  # no game for pairs already past
        penalties = self._penalties(pairs)
        vehicle_decision = self.vehicle_controller.decide_distances(safe(dv), safe(dp), self._drawn("vehicle", penalties))
        pedestrian_decision = self.pedestrian_controller.decide_distances(safe(dv), safe(dp), self._drawn("pedestrian", penalties))
        clock.lap("decide")
        vehicle_command, decided = self._vehicle_commands(sim, pairs, live, vehicle_decision)
        clock.lap("envelope")
        self._command_vehicles(sim, pairs, vehicle_command, decided)
        pedestrian_command = self._pedestrian_commands(sim, pairs, live, pedestrian_decision)
        clock.lap("command")
        # every policy's pairs are judged by the envelope (for fault and emergency counts): an
        # observer's judgement at the desired speed where the envelope does not drive
        judged = decided if decided is not None else envelope.pair_envelope(pairs, pairs["vehicle_desired"], self.scenario)
        self._record(pairs, live, vehicle_decision, pedestrian_decision, vehicle_command, pedestrian_command, judged,
                     decided is not None, penalties, now, recorder)
        clock.lap("record")

    def _right_of_way(self, sim: Any, pairs: dict[str, np.ndarray]) -> None:
        """Add each pair's right of way now: ``vehicle_priority`` (vehicles have it on the crossing: a
        priority junction's, or a walk signal showing red) and ``pedestrian_yields``: the person then
        waits, unless it shows intent, on the crossing already or stepping on (faster than
        ``intent_speed_mps`` and within ``intent_time_s`` of the kerb at its speed); with ``within_reach =
        "counts"`` also one standing where the vehicle's body can reach it (``reach_low``), with
        ``"before-zone"`` only while the vehicle is before its zone. With
        ``right_of_way.mode = "ignore"``, or ``safety = "none"`` (the paper's pure model), every crossing is a zebra."""
        settings = self.scenario["right_of_way"]
        if settings["mode"] == "ignore" or self.scenario["safety"] == "none":  # "none": the paper's pure model
            pairs["vehicle_priority"] = pairs["pedestrian_yields"] = np.zeros(len(pairs["vehicle"]), dtype=bool)
            return
        states = {light: sim.trafficlight.getRedYellowGreenState(light) for light in self._signals}
        pairs["vehicle_priority"] = self.conflicts.vehicle_priority(pairs["crossing"].tolist(), states)
        speed = pairs["person_speed"]
        stepping_on = (speed >= settings["intent_speed_mps"]) & (pairs["person_to_kerb"] <= settings["intent_time_s"] * speed)
        waiting = pairs["vehicle_priority"] & ~(pairs["person_on_crossing"] | stepping_on)
        if settings["within_reach"] != "yields":  # a turning body cuts the corner where people wait: they count
            in_reach = pairs["person_across"] >= pairs["reach_low"]
            if settings["within_reach"] == "before-zone":  # ... until the car is in the zone: then it leaves
                in_reach &= pairs["vehicle_distance"] > pairs["zone_before"]
            waiting &= ~in_reach
        pairs["pedestrian_yields"] = waiting

    def _penalties(self, pairs: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Each pair's vehicle's and pedestrian's own crash penalty (s): the scenario's number, or each
        agent's one draw from its distribution (seeded by the run's seed, its role and its id)."""
        configured, seed = self.scenario["penalties"], self.scenario["seed"]
        found = {}
        for role, column, key in (("vehicle", "vehicle", "vehicle_s"), ("pedestrian", "person", "pedestrian_s")):
            drawn = self._own_penalties[role]
            for agent in set(pairs[column].tolist()) - drawn.keys():
                drawn[agent] = draw_penalty(configured[key], seed, role, agent)
            found[role] = np.array([drawn[agent] for agent in pairs[column].tolist()])
        if self._takes_cost:  # a person who plays for a crossing where vehicles have the right of way risks more
            found["pedestrian"] = found["pedestrian"] + np.where(pairs["vehicle_priority"], self.scenario["right_of_way"]["taking_cost_s"], 0.0)
        return found

    def _drawn(self, role: str, penalties: dict[str, np.ndarray]) -> np.ndarray | None:
        """The role's per-pair penalties where they differ between pairs (drawn from a distribution, or a
        pedestrian's with the right-of-way cost); None: the controller's own."""
        varies = is_distribution(self.scenario["penalties"][f"{role}_s"]) or (role == "pedestrian" and self._takes_cost)
        return penalties[role] if varies else None

    def _record(self, pairs, live, vd, pd, vehicle_command, pedestrian_command, judged: EnvelopeDecision, enveloped: bool,
                penalties: dict[str, np.ndarray], now: float, recorder: metrics.Recorder) -> None:
        """Update every pair's interaction (column-wise: each rule below is one operation over all
        pairs) and write the live pairs' decision rows."""
        sc = self.scenario
        angle, chord = envelope.body_chord(pairs, sc["vehicles"]["length_m"], self.pair_finder.paths)
        gap = metrics.separation(pairs["person_xy"], pairs["vehicle_xy"], angle, chord,
                                 sc["vehicles"]["width_m"], sc["pedestrians"]["width_m"] / 2)
        dv, dp = pairs["vehicle_distance"], pairs["pedestrian_distance"]
        vehicle_speed, person_speed = pairs["vehicle_speed"], pairs["person_speed"]
        near = metrics.near_miss(dv, dp, vehicle_speed, person_speed, sc["decision_period_s"],
                                 sc["vehicles"]["length_m"], sc["vehicles"]["width_m"], sc["pedestrians"]["width_m"] / 2)
        vehicle_ids, person_ids = pairs["vehicle"].tolist(), pairs["person"].tolist()
        keys = list(zip(vehicle_ids, person_ids, pairs["crossing"].tolist()))
        controlled = pairs["vehicle_controlled"]
        distance, clear = envelope.zone(pairs, sc)
        band_low, band_high = envelope.band(pairs)
        # a pair first met past the conflict point is an interaction while the vehicle's body is still on
        # the crossing ahead of the person (people walk into a car standing there)
        tracked = live | ((distance + clear > 0) & (pairs["person_across"] < band_high))
        known = recorder.lookup(keys)
        recorded = tracked | (known >= 0)
        reported, stepping_speed = np.zeros(len(keys), dtype=bool), np.zeros(len(keys))
        for i, speed in self._attribute_contacts(keys, recorded.tolist(), gap.tolist()).items():
            reported[i], stepping_speed[i] = True, speed
        kept = np.flatnonzero(recorded)
        rows = recorder.rows([keys[i] for i in kept.tolist()], now, controlled[kept], known[kept])
        c = recorder.columns
        take = lambda values: values[kept]
        c["vehicle_u_crash"][rows], c["pedestrian_u_crash"][rows] = take(penalties["vehicle"]), take(penalties["pedestrian"])
        c["min_separation_m"][rows] = np.minimum(c["min_separation_m"][rows], take(gap))
        c["vehicle_min_speed_mps"][rows] = np.minimum(c["vehicle_min_speed_mps"][rows], take(vehicle_speed))
        c["pedestrian_min_speed_mps"][rows] = np.minimum(c["pedestrian_min_speed_mps"][rows], take(person_speed))
        c["near_miss"][rows] |= take(near)
        overlap, contact = take(gap) < 0, take(reported)
        collided_before = c["collision_sumo"][rows] | c["collision_geometric"][rows]
        can_stop = take(judged.can_stop)
        across, walk = take(pairs["person_across"]), take(pairs["person_walk"])
        last_across, last_walk = c["last_across"][rows], c["last_walk"][rows]
        # what the person did before any contact (after it, it is pushed about): did it keep to the assumption?
        broke = c["pedestrian_broke_assumption"][rows]
        judged_now = ~(collided_before | overlap | contact | broke) & ~np.isnan(last_across)
        # on the crossing, or (SUMO's own record) walking into the car as the contact began
        stepping_in = take(pairs["person_on_crossing"]) | (contact & (take(stepping_speed) >= MOVING_SPEED_MPS))
        waited, taking = metrics.taking_right_of_way(c["waited"][rows], take(pairs["pedestrian_yields"]), stepping_in,
                                                     take(pairs["vehicle_priority"]))
        c["took_right_of_way"][rows] |= taking
        # taking the right of way into the car is judged at SUMO's contact itself (a geometric overlap before it, a
        # waiting person beside a turning body, does not stop the judging): theirs if the car could no longer stop
        took_into = taking & contact & ~(c["collision_sumo"][rows] | broke) & ~np.isnan(last_across)
        breaks = breaks_assumption(across, walk, last_across, last_walk, take(band_low), take(band_high),
                                   sc["pedestrians"]["speed_mps"], sc["envelope"]["assumption"])
        breaking = took_into | (judged_now & (taking | breaks))
        last_speed = np.array([self._last_speeds.get(vehicle_ids[i], np.nan) for i in kept.tolist()])
        # a contact that begins with the car at a standstill is the person's, whatever it did before (the car stopped)
        begins = (overlap & ~collided_before) | (contact & ~c["collision_sumo"][rows])
        walked_in = begins & walked_into_standing_vehicle(take(vehicle_speed), last_speed)
        appeared = np.array([person_ids[i] in self._appeared for i in kept.tolist()], dtype=bool)
        c["pedestrian_broke_assumption"][rows], c["vehicle_could_stop_then"][rows] = metrics.judge_person(
            broke, c["vehicle_could_stop_then"][rows], breaking, walked_in, appeared, can_stop)
        c["last_across"][rows], c["last_walk"][rows], c["waited"][rows] = across, walk, waited
        c["collision_geometric"][rows] |= overlap
        c["collision_sumo"][rows] |= contact
        if enveloped:
            states = take(judged.state)
            commanded = controlled[kept]
            c["emergency_stop"][rows] |= commanded & (states == EMERGENCY)
            c["envelope_brake"][rows] |= commanded & (states == BRAKE)
        vehicle_past, person_past = take(dv) <= 0, take(dp) <= 0
        passed = np.where(vehicle_past & person_past, 3, np.where(vehicle_past, 1, np.where(person_past, 2, 0)))
        c["passed_first"][rows] = np.where(c["passed_first"][rows] == 0, passed, c["passed_first"][rows])
        self._record_decisions(pairs, kept[live[kept]], rows[live[kept]], controlled, vd, pd, vehicle_command, pedestrian_command,
                               judged if enveloped else None, penalties, now, recorder)
        recorder.close_unseen(now)
        self._last_speeds = dict(zip(vehicle_ids, vehicle_speed.tolist()))
        self._appeared = set()

    def _record_decisions(self, pairs, live, rows, controlled, vd, pd, vehicle_command, pedestrian_command,
                          decided: EnvelopeDecision | None, penalties: dict[str, np.ndarray], now: float,
                          recorder: metrics.Recorder) -> None:
        """The live pairs (indices ``live``, interaction rows ``rows``): decision counts, the first
        decision and first game of each interaction, and the decision rows."""
        sc = self.scenario
        shown_vehicle = np.where(pairs["vehicle_speed"] < SHOWN_SLOW_FRACTION * pairs["vehicle_desired"], SLOW, FAST)
        shown_person = np.where(pairs["person_speed"] < SHOWN_SLOW_FRACTION * sc["pedestrians"]["speed_mps"], SLOW, FAST)
        vehicle_action = np.where(controlled & self.vehicle_policy.plays_chicken, vd.action, shown_vehicle)[live]
        pedestrian_action = (pd.action if self.pedestrian_policy == "chicken" else shown_person)[live]
        interesting = vd.interesting[live]
        c = recorder.columns
        c["decisions"][rows] += 1
        c["vehicle_slow_steps"][rows] += vehicle_action == SLOW
        c["pedestrian_slow_steps"][rows] += pedestrian_action == SLOW
        c["games_played"][rows] += interesting
        first_game = interesting & (c["games_played"][rows] == 1)
        recorder.games_played += int(first_game.sum())
        first = first_game | (c["vehicle_action"][rows] == 0)  # the first decision, then the first game
        at = rows[first]
        for column, values in (("vehicle_boxes", vd.vehicle_boxes), ("pedestrian_boxes", vd.pedestrian_boxes),
                               ("vehicle_yield_prob", vd.vehicle_yield_prob), ("pedestrian_yield_prob", pd.pedestrian_yield_prob)):
            c[column][at] = values[live][first]
        c["vehicle_action"][at] = np.where(vehicle_action[first] == SLOW, 2, 1)
        c["pedestrian_action"][at] = np.where(pedestrian_action[first] == SLOW, 2, 1)
        if not recorder.records_decisions or not len(live):
            return
        states = decided.state[live] if decided is not None else np.full(len(live), "")
        recorder.write_decisions({
            "time_s": np.full(len(live), now), "interaction_id": c["interaction_id"][rows],
            "vehicle_id": pairs["vehicle"][live], "pedestrian_id": pairs["person"][live], "crossing_id": pairs["crossing"][live],
            "vehicle_policy": np.where(controlled[live], self.policy, "sumo-default"),
            "pedestrian_policy": np.full(len(live), self.pedestrian_policy),
            "vehicle_distance_m": pairs["vehicle_distance"][live].round(3), "pedestrian_distance_m": pairs["pedestrian_distance"][live].round(3),
            "vehicle_boxes": vd.vehicle_boxes[live], "pedestrian_boxes": vd.pedestrian_boxes[live], "game_boxes": vd.game_boxes[live],
            "interesting": interesting.astype(np.int8), "reason": vd.reason[live],
            # each agent's own yield probability: they differ between the two games with beliefs = "own"
            "vehicle_yield_prob": vd.vehicle_yield_prob[live].round(4), "pedestrian_yield_prob": pd.pedestrian_yield_prob[live].round(4),
            "vehicle_action": vehicle_action, "pedestrian_action": pedestrian_action,
            "vehicle_speed_mps": pairs["vehicle_speed"][live].round(4), "vehicle_command_mps": vehicle_command[live].round(4),
            "pedestrian_speed_mps": pairs["person_speed"][live].round(4), "pedestrian_command_mps": pedestrian_command[live].round(4),
            "envelope_state": np.where(controlled[live], states, ""),
            "vehicle_priority": pairs["vehicle_priority"][live].astype(np.int8),
            "vehicle_u_crash": penalties["vehicle"][live].round(4), "pedestrian_u_crash": penalties["pedestrian"][live].round(4),
        })

    def _attribute_contacts(self, keys: list[tuple[str, str, str]], recorded: list[bool], gaps: list[float]) -> dict[int, float]:
        """The pair indices that hold SUMO's new contacts, with the person's speed SUMO reported: of a
        (vehicle, person) pair met at several crossings, the one where they are closest. A contact no
        recorded pair holds is counted apart."""
        if not self._new_contacts:
            return {}
        closest: dict[tuple[str, str], int] = {}
        for i, key in enumerate(keys):
            contact = key[:2]
            if recorded[i] and contact in self._new_contacts and (contact not in closest or gaps[i] < gaps[closest[contact]]):
                closest[contact] = i
        self.untracked_contacts += len(self._new_contacts.keys() - closest.keys())
        held = {i: self._new_contacts[contact] for contact, i in closest.items()}
        self._new_contacts = {}
        return held

    # -- the loop ---------------------------------------------------------------------------
    def execute(self) -> dict[str, Any]:
        """Run to the scenario's end (or Ctrl-C); write every output; return the summary."""
        from tqdm import tqdm

        sc = self.scenario
        recorder = metrics.Recorder(self.out_dir, decisions=self.decisions, compressed=self.compressed)
        every = max(1, round(sc["decision_period_s"] / sc["step_length_s"]))
        steps = int(round(sc["duration_s"] / sc["step_length_s"]))
        complete, step, sim = False, 0, None
        bar = tqdm(total=round(sc["duration_s"]), unit="sim s", disable=not self.progress, leave=False,
                   desc=f"{sc.name} {self.policy}/{self.pedestrian_policy}")
        started = time.perf_counter()
        try:
            sim = self._start()  # in here: a Ctrl-C while the routes are written or SUMO loads ends in a summary too
            started = time.perf_counter()
            clock = self.clock
            clock.start()
            for step in range(1, steps + 1):
                sim.simulationStep()
                clock.lap("sumo_step")
                self._on_departures(sim, sim.simulation.getSubscriptionResults())
                for collision in sim.simulation.getCollisions():
                    if collision.type in ("crossing", "walkingarea", "sharedLane") or collision.victim in self.persons:
                        contact = (collision.collider, collision.victim)
                        if collision.colliderSpeed >= MOVING_SPEED_MPS:
                            self.moving_contacts.add(contact)
                        if contact not in self.sumo_collisions:
                            self.sumo_collisions.add(contact)
                            self._new_contacts[contact] = collision.victimSpeed
                    else:
                        self.vehicle_collisions.add((collision.collider, collision.victim))
                clock.lap("observe")
                if step % every == 0:
                    self._decide(sim, step * sc["step_length_s"], recorder)
                if step % max(1, round(1.0 / sc["step_length_s"])) == 0:  # once a simulated second
                    agents = sim.vehicle.getIDCount() + self.walking
                    self.agent_counts.append(agents)
                    bar.update(1)
                    bar.set_postfix(agents=agents, games=recorder.games_played, refresh=False)
                    clock.lap("observe")
            complete = True
        except KeyboardInterrupt:
            pass  # keep everything collected so far; the summary says incomplete
        except Exception as exc:
            if type(exc).__module__.split(".")[0] not in ("libsumo", "traci"):
                raise
            raise ChickenInputError(f"SUMO stopped at {step * sc['step_length_s']:g} s: {self._sumo_error(exc)}") from None
        finally:
            bar.close()
            wall = time.perf_counter() - started
            self.pair_finder.save_extents()
            recorder.close_all(step * sc["step_length_s"])
            recorder.shutdown()
            if sim is not None:
                _close_quietly(sim)  # writes tripinfo.xml
        summary = self._summary(recorder, complete, step * sc["step_length_s"], wall)
        metrics.write_summary(self.out_dir / "summary.json", summary)
        return summary

    def _summary(self, recorder: metrics.Recorder, complete: bool, sim_seconds: float, wall: float) -> dict[str, Any]:
        name = lambda file: self.out_dir / metrics.output_name(file, self.compressed)
        delays = metrics.agent_delays(name("tripinfo.xml"), name("agents.csv"))
        return {
            "scenario": self.scenario.name, "net": str(self.scenario["net"]), "policy": self.policy,
            "pedestrian_policy": self.pedestrian_policy, "seed": self.scenario["seed"],
            "chicken_share": self.scenario["chicken_share"],
            "vehicles_per_hour": self.scenario["vehicles"]["per_hour"],
            "pedestrians_per_hour": self.scenario["pedestrians"]["per_hour"],
            "sim_seconds": round(sim_seconds, 3), "wall_seconds": round(wall, 3),
            **{f"wall_seconds_{phase}": round(seconds, 3) for phase, seconds in self.clock.seconds.items()},
            "complete": complete, "vehicles_departed": self.departed["vehicles"], "pedestrians_departed": self.departed["pedestrians"],
            "peak_agents": max(self.agent_counts, default=0),
            "mean_agents": round(float(np.mean(self.agent_counts)), 1) if self.agent_counts else 0.0,
            **delays,
            "interactions": recorder.finished["interactions"], "games_played": recorder.finished["games_played"],
            # SUMO's contacts outside every recorded interaction count too, as the vehicle's fault (nothing shows otherwise)
            "near_misses": recorder.finished["near_misses"], "collisions": recorder.finished["collisions"] + self.untracked_contacts,
            "collisions_sumo": recorder.finished["collisions_sumo"] + self.untracked_contacts,
            "collisions_sumo_moving": len(self.moving_contacts),
            "collisions_geometric": recorder.finished["collisions_geometric"],
            "collisions_vehicle_at_fault": recorder.finished["collisions_vehicle_at_fault"] + self.untracked_contacts,
            "collisions_vehicle_at_fault_unconfirmed": recorder.finished["collisions_vehicle_at_fault_unconfirmed"],
            "collisions_pedestrian_caused": recorder.finished["collisions_pedestrian_caused"],
            "collisions_untracked": self.untracked_contacts,
            "emergency_stops": recorder.finished["emergency_stops"], "envelope_brakes": recorder.finished["envelope_brakes"],
            "safety": self.scenario["safety"] if self.enveloped else "none",
            "vehicle_vehicle_collisions": len(self.vehicle_collisions), "sumo_version": backend.version(),
            "interface": "traci" if self.traci else "libsumo",
        }


def _close_quietly(sim: Any) -> None:
    """Close SUMO; after a fatal error it may be gone already, and what was written still counts."""
    try:
        sim.close()
    except Exception:
        pass


def simulate(scenario: Scenario, policy: str, pedestrian_policy: str, out_dir: Path, gui: bool = False,
             progress: bool = True, traci: bool = False, decisions: bool = True, compressed: bool = False) -> dict[str, Any]:
    """Run ``scenario`` once with the given policies; outputs go to ``out_dir``; returns the summary.

    ``traci``: drive SUMO through TraCI's socket instead of libsumo (``gui`` implies it).
    ``decisions``: write ``decisions.csv``, a row per live pair per decision step (large: studies
    of many runs leave it off). ``compressed``: every output file gzipped (``.gz`` added to its name).
    """
    return Run(scenario, policy, pedestrian_policy, out_dir, gui=gui, progress=progress, traci=traci,
               decisions=decisions, compressed=compressed).execute()
