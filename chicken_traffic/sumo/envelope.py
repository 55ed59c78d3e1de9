"""The safety envelope (``chicken_traffic.safety``) on SUMO's pairs: their geometry, and who was at fault.

Geometry of a pair (``chicken_traffic.sumo.pairing`` columns, ``chicken_traffic.sumo.geometry``),
along each one's own path, so that a car turning onto a crossing at a slant is measured as it drives:

- the *band* is the stretch of the crossing the vehicle's body sweeps, with the person's radius and
  ``envelope.band_margin_m`` to spare, within the crossing's ends; the person's place in it is its arc
  length along the crossing's line (``person_across``), not the straight-line distance to the
  conflict point;
- the *conflict zone* on the vehicle's path is where its body overlaps the whole crossing (a person
  may walk anywhere on its width) widened by the person's radius, until its back has left it; where
  a car cannot stand between two crossings of its path, their zones are one (``PairFinder.extents``).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from chicken_traffic.safety import EMERGENCY, EnvelopeDecision, envelope, stopping_distance
from chicken_traffic.sumo.policies import yielding_speed
from chicken_traffic.sumo.geometry import Polylines


def band(pairs: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The band's edges on the crossing, in each person's walking direction (``geometry.band_extent``)."""
    return pairs["band_low"], pairs["band_high"]


def zone(pairs: Mapping[str, np.ndarray], scenario: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """Each vehicle's distance from its front to the near edge of its conflict zone, and the distance its
    front travels from there until its body has left the crossing; a vehicle that stops for a person
    stops before the crossing."""
    return pairs["vehicle_distance"] - pairs["zone_before"], pairs["zone_before"] + pairs["zone_after"]


def pair_envelope(pairs: Mapping[str, np.ndarray], command: np.ndarray, scenario: Mapping[str, Any],
                  accel: np.ndarray | float = 0.0, can_clear: np.ndarray | bool = True) -> EnvelopeDecision:
    """The envelope's cap of ``command`` for every pair, with the scenario's vehicle and envelope settings.

    ``accel``: the acceleration (m/s^2) the vehicle may be credited with to clear first (0: none);
    ``can_clear``: False where a leader leaves no room beyond the zone: no clearing first there.
    """
    settings, vehicles = scenario["envelope"], scenario["vehicles"]
    distance, clear = zone(pairs, scenario)
    low, high = band(pairs)
    across = pairs["person_across"]
    reaction = scenario["decision_period_s"] if settings["reaction_s"] == "period" else settings["reaction_s"]
    return envelope(command, pairs["vehicle_desired"], distance, clear, pairs["vehicle_speed"], low - across, high - across,
                    pairs["person_walk"], scenario["pedestrians"]["speed_mps"], period=scenario["decision_period_s"],
                    comfort_decel_mps2=vehicles["decel_mps2"], max_decel_mps2=vehicles["emergency_decel_mps2"],
                    reaction_s=reaction, stop_margin_m=settings["stop_margin_m"], assumption=settings["assumption"],
                    accel=accel, max_accel_mps2=vehicles["accel_mps2"],  # SUMO keeps to the vType's accel (speed mode bit 1)
                    clear_speed=np.where(can_clear, pairs["conflict_speed"], 0.0), pedestrian_reach=pairs["reach_low"] - across,
                    pedestrian_yields=pairs.get("pedestrian_yields", False))


def reachable_speed(decided: EnvelopeDecision, speed: np.ndarray, scenario: Mapping[str, Any]) -> np.ndarray:
    """The envelope's caps as SUMO commands under speed mode 51, which applies a command at once:
    no command brakes harder than the vType's ``decel`` in a decision period (a SLOW draw is reached
    in steps, as under SUMO's own limits) but an emergency, which brakes at ``emergencyDecel``."""
    vehicles, period = scenario["vehicles"], scenario["decision_period_s"]
    decel = np.where(decided.state == EMERGENCY, vehicles["emergency_decel_mps2"], vehicles["decel_mps2"])
    return np.maximum(decided.cap, speed - decel * period)


def keep_clear(pairs: Mapping[str, np.ndarray], cap: np.ndarray, can_clear: np.ndarray, scenario: Mapping[str, Any]) -> np.ndarray:
    """``cap`` lowered where a car must wait before the crossing (Autoware's stuck-vehicle and keep-clear
    rules): its leader is stuck and leaves no room beyond the zone (``can_clear`` False), so entering
    would leave it standing on the crossing in front of walkers. It waits ``STOP_MARGIN_M`` before the
    zone (``policies.yielding_speed``) where it can still stop there at its comfortable deceleration,
    braking no harder than that; a car already too close, or in the zone, drives on as capped. Never
    raises ``cap``."""
    distance, _ = zone(pairs, scenario)
    speed, decel, period = pairs["vehicle_speed"], scenario["vehicles"]["decel_mps2"], scenario["decision_period_s"]
    waits = ~np.asarray(can_clear, dtype=bool) & (distance > 0) & (distance >= stopping_distance(speed, decel))
    wait_speed = np.maximum(yielding_speed(pairs["vehicle_desired"], distance, decel, period), speed - decel * period)
    return np.where(waits, np.minimum(cap, wait_speed), cap)


def body_chord(pairs: Mapping[str, np.ndarray], length: float, paths: Polylines) -> tuple[np.ndarray, np.ndarray]:
    """Each pair's vehicle body as SUMO checks collisions with it: the straight chord from its back (a
    vehicle ``length`` behind its front along its path, ``pairs["path"]`` in ``paths``) to its front,
    as (angle in degrees clockwise from north, chord length). Far from the crossing the heading at the
    front does as well."""
    angle, chord = pairs["vehicle_angle"].astype(float), np.full(len(pairs["vehicle_angle"]), float(length))
    distance = pairs["vehicle_distance"]
    near = np.flatnonzero((distance < pairs["zone_before"] + length) & (distance > -(pairs["zone_after"] + 2 * length)))
    if len(near):
        back = paths.points_at(pairs["path"][near], pairs["path_station"][near] - distance[near] - length)
        step = pairs["vehicle_xy"][near] - back
        angle[near] = np.degrees(np.arctan2(step[:, 0], step[:, 1]))
        chord[near] = np.hypot(step[:, 0], step[:, 1])
    return angle, chord
