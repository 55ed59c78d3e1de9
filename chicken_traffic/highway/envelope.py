"""The safety envelope (:mod:`chicken_traffic.safety`) on the crosswalk: every vehicle's speed cap,
turned into an acceleration limit each simulation frame, and who was at fault in a contact.

**When.** Once a decision period, on the first simulation frame, once the ego has the agent's new
action and before the traffic acts or anything moves: the state the game decided on. Each
(vehicle, pedestrian) pair is capped with the vehicle's command for the period (:func:`commanded_speed`);
each vehicle takes the slowest of its pairs' caps (``safety.slowest_per_agent``).

**Committed vehicles clear.** A vehicle that can no longer stop before a pedestrian's zone is
*committed* and the envelope lets it clear rather than slow onto the crossing: a Chicken IDM
vehicle's SLOW draw is dropped for the period (its plain IDM, which still brakes for what is ahead
of it, drives it), and any other vehicle (the ego) is held at no less than its present speed,
whatever its action. A cap alone could not do this: SUMO's adapter sets the capped speed, here a
vehicle's own controller would otherwise still slow it.

**Cap to acceleration.** highway-env's vehicles are acceleration-controlled, so the period's cap
becomes, every frame of ``dt`` s, the limit ``max((cap - v) / dt, -decel)``: the acceleration that
reaches the cap by the end of the frame, braking no harder than the comfortable deceleration (the
maximum one in an emergency). The vehicle applies ``min(its own acceleration, limit)``: the
envelope never speeds a vehicle up and never brakes it harder than its own controller does, the
speed never rises above the cap, and a brake follows the envelope's own model (``v - decel * t``
down to the cap). The vehicle's own action is left as it chose it (restored after the frame), so
an action held for the period (highway-env's ContinuousAction) is limited afresh every frame.
No acceleration is credited for clearing first: highway-env's IDM (and a learning agent) need not
keep accelerating, so a vehicle standing at the crosswalk waits until every pedestrian that could
reach its path first has passed.

**Geometry** (vehicles drive along +x, pedestrians walk along y on the crosswalk), from each body's
present pose (a rectangle rotated by its heading):

- the *conflict zone* on the vehicle's path is the whole crosswalk (every pedestrian walks within
  it), so a vehicle that stops for a person stops before the crosswalk; clearing it takes its
  width plus the vehicle's extent along x;
- the *band* on the pedestrian's path is the vehicle's extent across the lane widened by the
  pedestrian's half size: the pedestrian touches the vehicle's path while its centre is in it;
- highway-env checks contacts one frame ahead at the present velocities and integrates position
  before speed (explicit Euler), so a stop from ``v`` ends ``v * dt / 2`` beyond ``v**2 / (2 a)``:
  the zone's near edge is moved 1.5 frames of travel at the present speed closer, and the band
  widened by one frame of the pedestrian's FAST walk. A stop that starts a period later, from a
  higher speed, needs more; the stop margin covers it while a vehicle gains no more than
  ``stop_margin / (1.5 dt)`` in a period (10 m/s with the defaults; FAST is 10 m/s).

**Fault.** A contact is ``collision_vehicle_at_fault`` unless the pedestrian broke the envelope's
assumption while the vehicle could no longer stop (``chicken_traffic.safety.breaks_assumption``,
the same rule as SUMO's): faster than FAST, slowing in the band below the walk-on floor, coming back.
Pedestrians here never do; but they *appear* (at reset and arriving at the kerbs), and a pedestrian
first seen when the vehicle could no longer stop before the zone counts as breaking it then: the
envelope cannot react to what it has not seen. A contact is highway-env's own test (its spherical
pre-check, then its polygon test: touching, or touching within the frame at the present velocities).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from highway_env import utils

from chicken_traffic.highway.pedestrian import Pedestrian
from chicken_traffic.highway.road import Crosswalk
from chicken_traffic.highway.vehicles import ChickenIDMVehicle, commanded_speed
from chicken_traffic.safety import BRAKE, COMMITTED, EMERGENCY, EnvelopeDecision, breaks_assumption, envelope, slowest_per_agent

SAFETY_MODES = ("envelope", "none")
"""``"envelope"``: the envelope caps every vehicle; ``"none"``: the paper's pure model (the envelope only judges faults)."""
EULER_AND_LOOKAHEAD_FRAMES = 1.5
"""Frames of travel a highway-env stop and contact test add: half a frame of Euler overshoot, one of look-ahead."""
ROLES = ("ego", "traffic")
COUNTS = ("collisions_vehicle_at_fault", "collisions_pedestrian_caused", "emergency_stops", "envelope_brakes")


@dataclass(frozen=True)
class EnvelopeSettings:
    """The envelope's settings for one environment (see ``CrosswalkEnv.default_config``)."""

    enforce: bool
    period: float
    frame: float
    pedestrian_fast_speed: float
    comfort_decel_mps2: float
    max_decel_mps2: float
    reaction_s: float | None
    stop_margin_m: float
    assumption: str

    def keywords(self) -> dict[str, Any]:
        """The keyword arguments of ``chicken_traffic.safety.envelope``."""
        return {"period": self.period, "comfort_decel_mps2": self.comfort_decel_mps2, "max_decel_mps2": self.max_decel_mps2,
                "reaction_s": self.reaction_s, "stop_margin_m": self.stop_margin_m, "assumption": self.assumption}


def settings_from_config(config: dict) -> EnvelopeSettings:
    """The envelope's settings that a ``CrosswalkEnv`` configuration implies."""
    return EnvelopeSettings(
        enforce=config["safety"] == "envelope", period=1.0 / config["policy_frequency"], frame=1.0 / config["simulation_frequency"],
        pedestrian_fast_speed=config["pedestrian_fast_speed"], comfort_decel_mps2=config["vehicle_decel_mps2"],
        max_decel_mps2=config["vehicle_emergency_decel_mps2"], reaction_s=config["envelope_reaction_s"],
        stop_margin_m=config["envelope_stop_margin_m"], assumption=config["envelope_assumption"])


def half_extents(length: np.ndarray, width: np.ndarray, heading: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Half the extent along x and along y of rectangles ``length`` x ``width`` rotated by ``heading``."""
    cos, sin = np.abs(np.cos(heading)), np.abs(np.sin(heading))
    return (length * cos + width * sin) / 2, (length * sin + width * cos) / 2


def pair_geometry(vehicles: Sequence[Any], pedestrians: Sequence[Pedestrian], crosswalk: Crosswalk,
                  settings: EnvelopeSettings) -> dict[str, np.ndarray]:
    """The envelope's geometry of every (vehicle, pedestrian) pair, vehicle-major, shape (V * P,).

    Keys: ``vehicle_distance``, ``clear_length`` (along the vehicle's path), ``pedestrian_near``,
    ``pedestrian_far``, ``pedestrian_speed`` (along the pedestrian's path) and ``across``, the
    pedestrian's centre against the vehicle's centre line in its walking direction (the band is
    ``[-band_half, band_half)`` in it), with ``band_half``, and ``vehicle_speed`` (never negative:
    highway-env's IDM may roll back a little when it stops).
    """
    position = np.array([v.position for v in vehicles], dtype=float).reshape(-1, 2)
    heading = np.array([v.heading for v in vehicles], dtype=float)
    speed = np.maximum(np.array([v.speed for v in vehicles], dtype=float), 0.0)
    along_x, along_y = half_extents(np.array([v.LENGTH for v in vehicles]), np.array([v.WIDTH for v in vehicles]), heading)
    allowance = EULER_AND_LOOKAHEAD_FRAMES * settings.frame * speed
    vehicle_distance = crosswalk.x - crosswalk.width / 2 - (position[:, 0] + along_x) - allowance
    clear_length = crosswalk.width + 2 * along_x + allowance

    walked = np.array([p.position for p in pedestrians], dtype=float).reshape(-1, 2)
    sign = np.array([p.walking_sign for p in pedestrians], dtype=float)
    walking = np.array([0.0 if p.crashed else p.speed for p in pedestrians], dtype=float)
    band_half = along_y[:, None] + Pedestrian.WIDTH / 2 + settings.frame * settings.pedestrian_fast_speed
    across = sign[None, :] * (walked[None, :, 1] - position[:, None, 1])
    count = len(pedestrians)
    return {"vehicle_distance": np.repeat(vehicle_distance, count), "clear_length": np.repeat(clear_length, count),
            "pedestrian_near": (-band_half - across).ravel(), "pedestrian_far": (band_half - across).ravel(),
            "pedestrian_speed": np.tile(walking, len(vehicles)), "across": across.ravel(),
            "band_half": np.broadcast_to(band_half, across.shape).ravel(), "vehicle_speed": np.repeat(speed, count)}


def acceleration_limit(cap: float, speed: float, decel: float, dt: float) -> float:
    """The highest acceleration (m/s^2) for the next frame of ``dt`` s: reach ``cap`` by its end,
    braking no harder than ``decel``."""
    return max((cap - speed) / dt, -decel)


@dataclass
class PairRecord:
    """What the envelope knows about one (vehicle, pedestrian) pair over an episode."""

    vehicle: Any
    last_across: float
    last_walk: float
    broke_assumption: bool = False
    vehicle_could_stop_then: bool = False
    emergency_stop: bool = False
    envelope_brake: bool = False
    contact: bool = False

    @property
    def vehicle_at_fault(self) -> bool:
        """A contact the vehicle could have avoided: the pedestrian kept to the assumption, or the
        vehicle could still stop when it stopped keeping to it."""
        return self.contact and (not self.broke_assumption or self.vehicle_could_stop_then)


@dataclass
class RoadEnvelope:
    """The envelope of one episode: decides once a decision period, limits every frame, counts."""

    settings: EnvelopeSettings
    due: bool = False
    """Decide on the next frame (set at the start of every decision period)."""
    limits: dict[Any, tuple[float, float, bool]] = field(default_factory=dict)
    """Each capped vehicle's (cap in m/s, deceleration allowed in m/s^2, held at its speed) for this period."""
    records: dict[tuple[Any, Any], PairRecord] = field(default_factory=dict)

    def decide(self, vehicles: Sequence[Any], pedestrians: Sequence[Pedestrian], crosswalk: Crosswalk) -> None:
        """Judge every pair (all modes) and, under ``"envelope"``, set this period's limits."""
        self.due, self.limits = False, {}
        if not vehicles or not pedestrians:
            return
        period = self.settings.period
        command, desired = np.array([commanded_speed(v, period) for v in vehicles]).reshape(-1, 2).T
        geometry = pair_geometry(vehicles, pedestrians, crosswalk, self.settings)
        count = len(pedestrians)
        decided = envelope(np.repeat(command, count), np.repeat(desired, count), geometry["vehicle_distance"], geometry["clear_length"],
                           geometry["vehicle_speed"], geometry["pedestrian_near"], geometry["pedestrian_far"],
                           geometry["pedestrian_speed"], self.settings.pedestrian_fast_speed, **self.settings.keywords())
        pairs = [(v, p) for v in vehicles for p in pedestrians]
        self._judge(pairs, geometry, decided)
        if self.settings.enforce:
            self._set_limits(vehicles, decided, count)

    def _judge(self, pairs: list[tuple[Any, Any]], geometry: dict[str, np.ndarray], decided: EnvelopeDecision) -> None:
        """Update each pair's record: first sight, the pedestrian assumption, emergency and brake flags."""
        fast, assumption = self.settings.pedestrian_fast_speed, self.settings.assumption
        states, can_stop = decided.state.tolist(), decided.can_stop.tolist()
        across, walk, half = geometry["across"].tolist(), geometry["pedestrian_speed"].tolist(), geometry["band_half"].tolist()
        for i, key in enumerate(pairs):
            record = self.records.get(key)
            if record is None:  # first sight: appearing within the vehicle's stopping distance breaks the assumption
                record = self.records[key] = PairRecord(key[0], across[i], walk[i], broke_assumption=not can_stop[i])
            elif not (record.broke_assumption or record.contact) and breaks_assumption(
                    across[i], walk[i], record.last_across, record.last_walk, -half[i], half[i], fast, assumption):
                record.broke_assumption, record.vehicle_could_stop_then = True, can_stop[i]
            record.last_across, record.last_walk = across[i], walk[i]
            if self.settings.enforce:
                record.emergency_stop |= states[i] == EMERGENCY
                record.envelope_brake |= states[i] == BRAKE

    def _set_limits(self, vehicles: Sequence[Any], decided: EnvelopeDecision, count: int) -> None:
        """Each moving vehicle's cap (the slowest of its pairs'; committed: clears), the deceleration
        allowed to reach it (the maximum if any of its pairs is an emergency, else the comfortable
        one) and, for a committed vehicle, clearing: SLOW dropped (Chicken IDM) or held at its speed."""
        owner = np.repeat(np.arange(len(vehicles)), count)
        committed = decided.state == COMMITTED
        caps = slowest_per_agent(owner, decided.cap, committed, decided.pedestrian_inside)
        emergency, clearing = np.zeros(len(vehicles), dtype=bool), np.zeros(len(vehicles), dtype=bool)
        np.logical_or.at(emergency, owner, decided.state == EMERGENCY)
        np.logical_or.at(clearing, owner, committed)
        for index, cap in caps.items():
            vehicle = vehicles[index]
            if vehicle.crashed:
                continue
            chicken = isinstance(vehicle, ChickenIDMVehicle)
            if clearing[index] and chicken:
                vehicle.speed_multiplier = 1.0
            decel = self.settings.max_decel_mps2 if emergency[index] else self.settings.comfort_decel_mps2
            self.limits[vehicle] = (cap, decel, bool(clearing[index] and not chicken))

    @contextmanager
    def limiting(self, dt: float) -> Iterator[None]:
        """Within the block (one frame's physics), every capped vehicle accelerates at no more than
        its :func:`acceleration_limit` (and, held, no less than keeping its speed below that); its
        own action is given back afterwards."""
        own = {}
        for vehicle, (cap, decel, held) in self.limits.items():
            limit = acceleration_limit(cap, vehicle.speed, decel, dt)
            wanted = float(vehicle.action["acceleration"])
            applied = min(max(wanted, min(limit, 0.0)) if held else wanted, limit)
            if not vehicle.crashed and applied != wanted:
                own[vehicle] = vehicle.action
                vehicle.action = {**vehicle.action, "acceleration": applied}
        try:
            yield
        finally:
            for vehicle, action in own.items():
                vehicle.action = action

    def record_contacts(self, vehicles: Sequence[Any], pedestrians: Sequence[Pedestrian], dt: float) -> None:
        """Mark the pairs that touch this frame, by highway-env's own collision test."""
        if not vehicles or not pedestrians:
            return
        vehicle_xy = np.array([v.position for v in vehicles], dtype=float)
        pedestrian_xy = np.array([p.position for p in pedestrians], dtype=float)
        reach = (np.array([v.diagonal for v in vehicles])[:, None] + np.array([p.diagonal for p in pedestrians])[None, :]) / 2
        reach = reach + np.array([v.speed for v in vehicles])[:, None] * dt
        close = np.linalg.norm(vehicle_xy[:, None, :] - pedestrian_xy[None, :, :], axis=-1) <= reach
        for i, j in zip(*np.nonzero(close), strict=True):
            vehicle, pedestrian = vehicles[i], pedestrians[j]
            record = self.records.get((vehicle, pedestrian))
            if record is None or record.contact:
                continue
            intersecting, will_intersect, _ = utils.are_polygons_intersecting(
                vehicle.polygon(), pedestrian.polygon(), vehicle.velocity * dt, pedestrian.velocity * dt)
            record.contact = bool(intersecting or will_intersect)

    def metrics(self, ego: Any) -> dict[str, int]:
        """Episode counts so far, for the ego and for the traffic: contacts by fault, emergency stops
        and envelope brakes (pairs with at least one)."""
        counts = {f"{role}_{name}": 0 for role in ROLES for name in COUNTS}
        for record in self.records.values():
            role = "ego" if record.vehicle is ego else "traffic"
            counts[f"{role}_collisions_vehicle_at_fault"] += record.vehicle_at_fault
            counts[f"{role}_collisions_pedestrian_caused"] += record.contact and not record.vehicle_at_fault
            counts[f"{role}_emergency_stops"] += record.emergency_stop
            counts[f"{role}_envelope_brakes"] += record.envelope_brake
        return counts
