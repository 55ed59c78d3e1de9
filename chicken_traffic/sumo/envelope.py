"""The safety envelope (``chicken_traffic.safety``) on SUMO's pairs: their geometry, and who was at fault.

Geometry of a pair (``chicken_traffic.sumo.pairing`` columns), from the person's position against the
vehicle's lane at the conflict point:

- the *band* is the lane's centre line widened by half the vehicle's width, the person's radius and
  ``envelope.band_margin_m``, within the crossing's ends; the person's place in it is its offset across
  the lane (``person_across``), not the straight-line distance to the conflict point, which overstates
  how far a person walking off the crossing's centre is;
- the *conflict zone* on the vehicle's path is the whole crossing (a person may walk anywhere on its
  width), widened by the person's radius, plus the vehicle's length to clear it.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from chicken_traffic.safety import EMERGENCY, EnvelopeDecision, envelope


def band_half_width(scenario: Mapping[str, Any]) -> float:
    """Half the width (m) of the band a vehicle sweeps across a person's path."""
    return scenario["vehicles"]["width_m"] / 2 + scenario["pedestrians"]["width_m"] / 2 + scenario["envelope"]["band_margin_m"]


def band(pairs: Mapping[str, np.ndarray], scenario: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """The band's edges across the lane, in each person's walking direction: the lane's centre line
    plus and minus :func:`band_half_width`, within the crossing (off its ends a person is on the
    footway, where no vehicle drives)."""
    half = band_half_width(scenario)
    return np.maximum(-half, pairs["crossing_from"]), np.minimum(half, pairs["crossing_to"])


def zone(pairs: Mapping[str, np.ndarray], scenario: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """Each vehicle's distance from its front to the near edge of its conflict zone, and the length to
    clear it: the whole crossing (its width plus a person's radius each side), where anyone on it may
    walk, and the vehicle's length; a vehicle that stops for a person stops before the crossing."""
    half = pairs["half_width"] + scenario["pedestrians"]["width_m"] / 2
    return pairs["vehicle_distance"] - half, 2 * half + scenario["vehicles"]["length_m"]


def pair_envelope(pairs: Mapping[str, np.ndarray], command: np.ndarray, scenario: Mapping[str, Any],
                  accel: np.ndarray | float = 0.0) -> EnvelopeDecision:
    """The envelope's cap of ``command`` for every pair, with the scenario's vehicle and envelope settings.

    ``accel``: the acceleration (m/s^2) the vehicle may be credited with to clear first (0: none).
    """
    settings, vehicles = scenario["envelope"], scenario["vehicles"]
    distance, clear = zone(pairs, scenario)
    low, high = band(pairs, scenario)
    across = pairs["person_across"]
    reaction = scenario["decision_period_s"] if settings["reaction_s"] == "period" else settings["reaction_s"]
    return envelope(command, pairs["vehicle_desired"], distance, clear, pairs["vehicle_speed"], low - across, high - across,
                    pairs["person_walk"], scenario["pedestrians"]["speed_mps"], period=scenario["decision_period_s"],
                    comfort_decel_mps2=vehicles["decel_mps2"], max_decel_mps2=vehicles["emergency_decel_mps2"],
                    reaction_s=reaction, stop_margin_m=settings["stop_margin_m"], assumption=settings["assumption"],
                    accel=accel, max_accel_mps2=vehicles["accel_mps2"],  # SUMO keeps to the vType's accel (speed mode bit 1)
                    clear_speed=pairs["conflict_speed"])


def reachable_speed(decided: EnvelopeDecision, speed: np.ndarray, scenario: Mapping[str, Any]) -> np.ndarray:
    """The envelope's caps as SUMO commands under speed mode 51, which applies a command at once:
    no command brakes harder than the vType's ``decel`` in a decision period (a SLOW draw is reached
    in steps, as under SUMO's own limits) but an emergency, which brakes at ``emergencyDecel``."""
    vehicles, period = scenario["vehicles"], scenario["decision_period_s"]
    decel = np.where(decided.state == EMERGENCY, vehicles["emergency_decel_mps2"], vehicles["decel_mps2"])
    return np.maximum(decided.cap, speed - decel * period)
