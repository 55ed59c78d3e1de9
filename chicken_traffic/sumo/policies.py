"""Vehicle policies (one registry) and the speed commands they send (safety code: it sets speeds).

Each vehicle policy says whether it sends commands at all, the SUMO speed mode its vehicles drive
in while it commands them, and the speed it commands for each (vehicle, pedestrian) pair. The
runner looks only at these three things, so a policy that sends no command (``sumo-default``)
never touches a vehicle: its runs are plain SUMO runs on the same routes (a test checks that).

| policy | commands | what it does |
|---|---|---|
| ``chicken`` | yes | the game's FAST = desired speed, SLOW = ``desired * slow_multiplier`` |
| ``ttc-margin`` | yes | Autoware's crosswalk rule: pass when the times to the conflict point differ by a margin, else stop |
| ``sumo-default`` | no | SUMO's own junction model and pedestrian priority |
| ``always-yield`` | yes | stop before the crossing for every approaching pedestrian (the Freezing Robot Problem) |
| ``never-yield`` | yes | always the desired speed |

Pedestrian policies (the runner commands them): ``chicken``, ``sumo-default`` and ``assertive``
(always walks on at full speed).

Invariants, for every input including NaN, infinite or negative numbers:
- a command is finite and within ``[0, desired]`` when ``desired`` is finite and >= 0: never
  faster than the speed it modulates; otherwise it is 0 (stop: bad input never speeds a vehicle up);
- multipliers are clipped to ``[0, 1]`` (NaN counts as 0), so a bad decision can only slow an
  agent down;
- NaN distances or times stop (yield), never pass.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from chicken_traffic.safety import clean_multiplier

SPEED_MODE_SUMO = 31
"""SUMO's default speed mode: all checks on, including right of way at intersections."""
SPEED_MODE_NO_YIELD = 55
"""Bits 0, 1, 2, 4, 5: keep the safe gap to the leader, acceleration and deceleration limits and
red-light braking; bit 3 off and bit 5 on: disregard right of way at junctions, the only switch
(SUMO 1.28, measured) that stops a vehicle from braking for pedestrians on a crossing. It also
drops right of way against other vehicles at that junction, so it is set only while a vehicle
has a pedestrian conflict ahead."""

SPEED_MODE_ENVELOPE = 51
"""Speed mode 55 without bit 2 (respect the vType's deceleration): SUMO then applies a command at
once, so an emergency stop at ``emergencyDecel`` happens within the step; the envelope limits each
command's deceleration itself. With 55 SUMO caps braking at ``decel`` (measured, SUMO 1.28). Used
at mid-block crossings, where right of way is only against people."""
SPEED_MODE_ENVELOPE_JUNCTION = 27
"""Bits 0, 1, 3, 4: SUMO's own mode without bit 2, for crossings at junctions where vehicle streams
cross: dropping right of way there makes vehicles collide with each other (measured on the grid),
so SUMO keeps it, against people on priority crossings too."""

LANE_CHANGE_MODE_SUMO = 1621
"""SUMO's default lane-change mode."""
LANE_CHANGE_MODE_NEAR_PEOPLE = 512
"""No lane change of the vehicle's own (only TraCI's, respecting other vehicles): under the envelope,
for a policy vehicle while a crossing on its way, within the lookahead or just behind it, has people
near it. The envelope judges the lane a vehicle is on; a car that changed lanes at a crossing (SUMO
changes lanes on a junction's parallel internal lanes too) met people in the other lane's band that
it had not been judged against (the OSM city, seeds 0, 1 and 2)."""

STOP_MARGIN_M = 1.0
"""How far before the crossing's edge a yielding vehicle aims to stand."""
STOPPED_SPEED_MPS = 0.1
"""A vehicle slower than this counts as standing (for ``ttc-margin``'s no-intention timeout)."""


def _clean_desired(desired: np.ndarray) -> np.ndarray:
    desired = np.asarray(desired, dtype=float)
    return np.where(np.isfinite(desired) & (desired >= 0), desired, 0.0)


def modulated_speed(desired: np.ndarray, multiplier: np.ndarray) -> np.ndarray:
    """``desired * multiplier`` with the multiplier made safe (``safety.clean_multiplier``: clipped to
    [0, 1], NaN stops); never above desired."""
    return _clean_desired(desired) * clean_multiplier(multiplier)


def yielding_speed(desired: np.ndarray, distance_to_crossing: np.ndarray, decel: float, period: float = 0.0) -> np.ndarray:
    """The fastest speed to hold for the next ``period`` from which braking at ``decel`` still stops
    ``STOP_MARGIN_M`` before the crossing: the root of ``v * period + v**2 / (2 decel) = room``,
    ``v = decel * (sqrt(period**2 + 2 room / decel) - period)`` with ``room = distance - margin``
    (``period`` 0: the continuous braking curve ``sqrt(2 decel room)``), capped at desired.

    A vehicle whose front is already on the crossing (negative distance) clears it at the desired
    speed rather than stopping on it. NaN distances stop.
    """
    desired = _clean_desired(desired)
    distance = np.asarray(distance_to_crossing, dtype=float)
    decel = min(float(decel), 1e6) if np.isfinite(decel) and decel > 1e-6 else 0.0  # no braking to speak of: stop
    room = np.clip(np.where(np.isfinite(distance), distance - STOP_MARGIN_M, 0.0), 0.0, 1e9)  # clipped: no overflow
    period = max(float(period), 0.0)
    reachable = decel * (np.sqrt(period**2 + 2.0 * room / decel) - period) if decel > 0 else np.zeros_like(room)
    return np.where(np.isfinite(distance) & (distance < 0), desired, np.minimum(desired, reachable))


def ttc_margin_passes(vehicle_distance: np.ndarray, vehicle_speed: np.ndarray, pedestrian_distance: np.ndarray,
                      pedestrian_speed: np.ndarray, vehicle_stopped_s: np.ndarray, settings: Mapping[str, Any]) -> np.ndarray:
    """Whether ``ttc-margin`` lets the vehicle go on (True) or makes it yield (False), per pair.

    Autoware Universe's crosswalk module (``pass_judge``), with ``settings`` the scenario's
    ``[ttc_margin]`` table:

    - ``TTC = max(0, d_v - stop_distance_m) / max(v_v, min_vehicle_speed_mps)``, the vehicle's
      time to the conflict point; ``TTV = max(0, d_p) / max(v_p, min_pedestrian_speed_mps)``;
    - the vehicle passes first when ``TTV > TTC + ego_pass_first_margin_s + additional_margin_s``,
      passes after the pedestrian when ``TTC > TTV + ego_pass_later_margin_s + additional_margin_s``;
    - a pedestrian slower than ``stopped_pedestrian_speed_mps`` is ignored once the vehicle has
      stood for its no-intention-to-walk timeout: ``no_intention_timeout_s`` interpolated
      linearly over ``no_intention_distance_m`` by the pedestrian's distance;
    - otherwise it yields. NaN inputs yield.
    """
    s = settings
    ttc = np.maximum(vehicle_distance - s["stop_distance_m"], 0.0) / np.maximum(vehicle_speed, s["min_vehicle_speed_mps"])
    ttv = np.maximum(pedestrian_distance, 0.0) / np.maximum(pedestrian_speed, s["min_pedestrian_speed_mps"])
    first = ttv > ttc + s["ego_pass_first_margin_s"] + s["additional_margin_s"]
    later = ttc > ttv + s["ego_pass_later_margin_s"] + s["additional_margin_s"]
    timeout = np.interp(pedestrian_distance, s["no_intention_distance_m"], s["no_intention_timeout_s"])
    no_intention = (pedestrian_speed < s["stopped_pedestrian_speed_mps"]) & (vehicle_stopped_s >= timeout)
    return first | later | no_intention  # every comparison with NaN is False: yield


Rule = Callable[[Mapping[str, np.ndarray], np.ndarray, Mapping[str, Any]], np.ndarray]
"""A policy's command (m/s) for each pair: ``rule(pairs, multiplier, scenario)`` with the pairs'
columns (``chicken_traffic.sumo.pairing``), the game's speed multipliers and the scenario."""


def _chicken(pairs: Mapping[str, np.ndarray], multiplier: np.ndarray, scenario: Mapping[str, Any]) -> np.ndarray:
    return modulated_speed(pairs["vehicle_desired"], multiplier)


def _never_yield(pairs: Mapping[str, np.ndarray], multiplier: np.ndarray, scenario: Mapping[str, Any]) -> np.ndarray:
    return _clean_desired(pairs["vehicle_desired"])


def _always_yield(pairs: Mapping[str, np.ndarray], multiplier: np.ndarray, scenario: Mapping[str, Any]) -> np.ndarray:
    return yielding_speed(pairs["vehicle_desired"], pairs["vehicle_distance"] - pairs["zone_before"],
                          scenario["vehicles"]["decel_mps2"], scenario["decision_period_s"])


def _ttc_margin(pairs: Mapping[str, np.ndarray], multiplier: np.ndarray, scenario: Mapping[str, Any]) -> np.ndarray:
    passes = ttc_margin_passes(pairs["vehicle_distance"], pairs["vehicle_speed"], pairs["pedestrian_distance"],
                               pairs["person_speed"], pairs["vehicle_stopped_s"], scenario["ttc_margin"])
    return np.where(passes, _clean_desired(pairs["vehicle_desired"]), _always_yield(pairs, multiplier, scenario))


@dataclass(frozen=True)
class VehiclePolicy:
    """A vehicle policy: its command rule (None: it never commands), its speed mode."""

    name: str
    rule: Rule | None
    """None: the runner never touches its vehicles (SUMO drives them as in a plain SUMO run)."""
    speed_mode: int = SPEED_MODE_NO_YIELD
    """The SUMO speed mode while the policy commands a vehicle (SUMO's own otherwise)."""
    plays_chicken: bool = False
    """Its commands (and recorded actions) are the game's decisions."""
    needs_standing_time: bool = False
    """Its rule reads the pairs' ``vehicle_stopped_s`` (how long each vehicle has stood), which the
    runner tracks only then: a Python loop over every pair a step on a city net."""

    @property
    def commands(self) -> bool:
        return self.rule is not None


VEHICLE_POLICIES: dict[str, VehiclePolicy] = {policy.name: policy for policy in (
    VehiclePolicy("chicken", _chicken, plays_chicken=True),
    VehiclePolicy("ttc-margin", _ttc_margin, needs_standing_time=True),
    VehiclePolicy("sumo-default", None),
    VehiclePolicy("always-yield", _always_yield, speed_mode=SPEED_MODE_SUMO),  # SUMO's own yielding stays on too
    VehiclePolicy("never-yield", _never_yield),
)}
"""Every vehicle policy by name, in the order tables and plots show them."""
