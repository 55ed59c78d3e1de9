"""The safety envelope (:mod:`chicken_traffic.safety`) on the pod: its pairs from the pose, nav2's plan and the tracks.

The envelope decides per (pod, pedestrian) pair from distances along each one's own path; this module
measures them in the map frame, as ``chicken_traffic.sumo.envelope`` does on SUMO's lanes. With
``H = vehicle.width / 2 + pedestrian_radius + envelope.band_margin`` (half the band the pod sweeps
across a pedestrian's path: both bodies and a margin) and ``Z = vehicle.width / 2 + pedestrian_radius``
(how far apart their centres touch):

- a **walking** pedestrian (a fresh track at least the controller's ``min_pedestrian_speed``) is
  predicted along its straight line, as the controller predicts it. Where the line crosses the plan
  ahead of the pod, at the angle θ, the *band* is ``±H / |sin θ|`` along the line about the crossing
  and the *conflict zone* ``±Z / |sin θ|`` along the plan. The first crossing ahead of the pedestrian
  (it approaches) and the first behind it (it is crossing, or past) are one pair each;
- a **standing** pedestrian (slower, seen only once, or inside the band without a crossing, such as
  one walking along the plan) may set off in any direction at any moment: its way in is the
  shortest, to its closest point of the plan (θ = 90°), with no credit for walking;
- a **stale** track (no detection for ``perception_timeout``) is not gone: it may have kept walking
  along its line or turned, at up to its FAST speed. So it has both: its line's crossings, without
  credit for walking on, and a standing pair where it was last seen; their bands, and the standing
  pair's zone, grow by ``FAST × age`` (a fresh track's the same way by its short age; a fresh
  walking track's zone does not grow). A zone grows toward the pod only as far as the pod can still
  stop before it (at its maximum deceleration): growth alone never leaves the pod unable to stop.

Only a fresh walking pedestrian's crossing can make the pod ``committed`` (too late to stop before
the zone, so it clears it and the other pairs whose pedestrian is outside the band do not make it
brake onto it, :func:`chicken_traffic.safety.slowest_per_agent`): a standing or stale pedestrian's
zone only bounds where it could be, so there the pod goes on at no more than the game's command
and every other pair still binds.

The pod's front is ``vehicle.front`` ahead of its pose along the plan; it has cleared a zone when its
back, ``vehicle.length`` behind the front, has left it. A walking pedestrian whose line meets the
plan nowhere ahead and who is outside the band is no pair: its heading is trusted for one period,
and the next decision sees it turn.

The pod's speed is its measured one (``speed_source: odometry``, the default): the planar norm of
``/rtabmap_odom``'s twist, given by the core. Under ``speed_source: commanded`` it is the node's last
commanded one: the motor driver takes this node's output, so the pod moves no faster than the node
last told it (under a feasible ramp, the envelope's own braking).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from chicken_traffic.controller import ControllerConfig
from chicken_traffic.geometry import first_conflict, path_progress
from chicken_traffic.safety import BRAKE, COMMITTED, EMERGENCY, FREE, KEEP_OPTION, STATES, envelope, slowest_per_agent, stopping_distance
from vehicle_io.tracking import Track

OFF, INACTIVE, FAILED = "off", "inactive", "error"
"""The node's envelope states besides the core's: ``safety: none``; no pose or plan to place the pod;
an exception in the envelope's code (a stop for that period)."""
STOPPING = (BRAKE, EMERGENCY, FAILED)
"""States in which every decision publishes the capped command itself, whether nav2 sends one or not."""
MIN_SPEED_MPS = 1e-6
"""A pod speed below this counts as standing (and keeps subnormal numbers out of the envelope's arithmetic)."""
MIN_SIN = 0.05
"""|sin θ| below this counts as this: a near-parallel crossing's band and zone are long, not infinite."""

DESCRIPTIONS = {
    FREE: "the pod clears first, or the pedestrian is past",
    KEEP_OPTION: "the pod can still stop before the conflict zone",
    BRAKE: "braking to stop before the conflict zone",
    EMERGENCY: "emergency stop",
    COMMITTED: "too late to stop before the zone: going on",
}


@dataclass(frozen=True)
class EnvelopeStatus:
    """The envelope's verdict for one decision, as the status JSON and ``/diagnostics`` carry it.

    ``cap_mps`` None: no cap. The distances are the binding pair's (see :class:`Pairs`)."""

    state: str
    cap_mps: float | None = None
    message: str = ""
    clears: bool = False
    """Committed to a fresh walking pedestrian's crossing: the pod clears it, the game's SLOW does not apply."""
    track: str | None = None
    vehicle_distance_m: float | None = None
    clear_length_m: float | None = None
    pedestrian_near_m: float | None = None
    pedestrian_far_m: float | None = None
    pedestrian_inside: bool | None = None
    can_stop: bool | None = None
    stale: bool | None = None
    vehicle_speed_mps: float | None = None
    speed_source: str | None = None
    pairs: int = 0


@dataclass(frozen=True)
class Pairs:
    """The pod's pairs, arrays of shape (K,), in :func:`chicken_traffic.safety.envelope`'s terms."""

    track: np.ndarray
    vehicle_distance: np.ndarray
    """m from the pod's front to the zone's near edge along the plan (negative once the front is in), before growth."""
    clear_length: np.ndarray
    """m the front travels from that edge until the back has left the zone, before growth."""
    zone_growth: np.ndarray
    """m the zone grows by at each end (a standing or stale track's uncertainty)."""
    near: np.ndarray
    far: np.ndarray
    """m from the pedestrian to the band's near and far edges along its path."""
    walk: np.ndarray
    """m/s along its path (0: standing or stale, no credit)."""
    stale: np.ndarray
    trusted: np.ndarray
    """A fresh walking pedestrian's crossing: the only kind that can commit the pod."""

    def __len__(self) -> int:
        return len(self.track)


def _clean_plan(plan: np.ndarray) -> np.ndarray:
    """``plan`` without repeated consecutive points (every segment then has a length and a direction)."""
    moves = np.any(np.diff(plan, axis=0) != 0, axis=1)
    return plan[np.concatenate([[True], moves])]


def _along(plan: np.ndarray, arcs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The points of ``plan`` at arc lengths ``arcs`` (clamped to the plan) and its unit tangents there."""
    delta = np.diff(plan, axis=0)
    length = np.hypot(delta[:, 0], delta[:, 1])
    start = np.concatenate([[0.0], np.cumsum(length)[:-1]])
    arcs = np.where(np.isfinite(arcs), arcs, 0.0)
    index = np.clip(np.searchsorted(start, arcs, side="right") - 1, 0, len(delta) - 1)
    fraction = np.clip((arcs - start[index]) / length[index], 0.0, 1.0)
    return plan[index] + fraction[:, None] * delta[index], delta[index] / length[index, None]


@dataclass(frozen=True)
class PodEnvelope:
    """The envelope's settings on the pod (from the node's configuration) and its two steps."""

    length: float
    width: float
    front: float
    pedestrian_radius: float
    band_margin: float
    pedestrian_fast_speed: float
    min_pedestrian_speed: float
    stale_after_ns: int
    kinematics: Mapping[str, Any]
    """Keyword arguments of :func:`chicken_traffic.safety.envelope` (period, decelerations, ...)."""

    @classmethod
    def from_config(cls, config: Mapping[str, Any], controller: ControllerConfig) -> PodEnvelope:
        """The pod's envelope from the node's settings and its controller's (FAST speeds)."""
        settings, vehicle = config["envelope"], config["vehicle"]
        period = config["update_period"]
        return cls(
            length=vehicle["length"], width=vehicle["width"], front=vehicle["front"],
            pedestrian_radius=config["pedestrian_radius"], band_margin=settings["band_margin"],
            pedestrian_fast_speed=controller.pedestrian_fast_speed, min_pedestrian_speed=controller.min_pedestrian_speed,
            stale_after_ns=int(config["perception_timeout"] * 1e9),
            kinematics={"period": period, "comfort_decel_mps2": settings["comfort_decel"], "max_decel_mps2": settings["max_decel"],
                        "reaction_s": period if settings["reaction"] is None else settings["reaction"],
                        "stop_margin_m": settings["stop_margin"], "assumption": settings["assumption"]},
        )

    def pairs(self, vehicle_xy: tuple[float, float], plan: np.ndarray, tracks: Mapping[str, Track], now_ns: int) -> Pairs:
        """The pod's pairs with every track of ``tracks`` (at least one; see the module docstring for the geometry)."""
        keys = list(tracks)
        plan = _clean_plan(np.asarray(plan, dtype=float))
        position = np.array([tracks[k].position for k in keys], dtype=float).reshape(-1, 2)
        velocity = np.array([tracks[k].velocity or (0.0, 0.0) for k in keys], dtype=float).reshape(-1, 2)
        age_ns = np.maximum(now_ns - np.array([tracks[k].seen_ns for k in keys], dtype=np.int64), 0)
        stale = age_ns > self.stale_after_ns
        grow = self.pedestrian_fast_speed * age_ns * 1e-9
        speed = np.hypot(velocity[:, 0], velocity[:, 1])
        measured = np.array([tracks[k].velocity is not None for k in keys], dtype=bool)
        moving = measured & (speed >= max(self.min_pedestrian_speed, 1e-9))  # last seen walking: a line to follow
        heading = velocity / np.where(moving, speed, 1.0)[:, None]
        walk = np.where(stale, 0.0, speed)
        paths = np.broadcast_to(plan, (len(keys), *plan.shape))
        vehicles = np.broadcast_to(np.asarray(vehicle_xy, dtype=float), (len(keys), 2))
        progress = path_progress(plan[None], vehicles[:1])[0][0]

        pairs, crossed = [], np.zeros(len(keys), dtype=bool)
        for sign in (1.0, -1.0):  # ahead of the pedestrian, then behind it
            ahead, distance, _ = first_conflict(paths, vehicles, position, sign * heading)
            found = moving & np.isfinite(ahead)
            _, tangent = _along(plan, progress + ahead)
            sin = np.clip(np.abs(heading[:, 0] * tangent[:, 1] - heading[:, 1] * tangent[:, 0]), MIN_SIN, 1.0)
            pairs.append((found, {**self._pair(ahead, sign * distance, sin, walk, grow, 0.0), "trusted": ~stale}))
            crossed |= found
        arc, _ = path_progress(paths, position)
        closest, _ = _along(plan, arc)
        offset = np.hypot(*(position - closest).T)
        standing = ~moving | stale | (~crossed & (offset < self.band_half + grow))
        untrusted = np.zeros(len(keys), dtype=bool)
        pairs.append((standing, {**self._pair(arc - progress, offset, np.ones(len(keys)), np.zeros(len(keys)), grow, grow), "trusted": untrusted}))

        fields = {name: np.concatenate([values[name][mask] for mask, values in pairs]) for name in pairs[0][1]}
        index = np.concatenate([np.flatnonzero(mask) for mask, _ in pairs])
        return Pairs(track=np.array(keys, dtype=object)[index], stale=stale[index], **fields)

    @property
    def zone_half(self) -> float:
        """m between the pod's centre line and a pedestrian's centre when their bodies touch."""
        return self.width / 2 + self.pedestrian_radius

    @property
    def band_half(self) -> float:
        """Half the band's width across the plan (m): the bodies and the margin."""
        return self.zone_half + self.band_margin

    def _pair(self, ahead: np.ndarray, along: np.ndarray, sin: np.ndarray, walk: np.ndarray, grow_band: np.ndarray,
              grow_zone: np.ndarray | float) -> dict[str, np.ndarray]:
        """A pair's distances from the crossing ``ahead`` of the pod's pose (m along the plan), ``along``
        the pedestrian's path (m, negative: behind it) at angle ``sin`` (|sin θ|), its band and zone grown."""
        zone = self.zone_half / sin
        band = self.band_half / sin + grow_band
        return {"vehicle_distance": ahead - self.front - zone, "clear_length": 2 * zone + self.length,
                "zone_growth": np.broadcast_to(grow_zone, np.shape(ahead)), "near": along - band, "far": along + band, "walk": walk}

    def zone(self, pairs: Pairs, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """Each pair's distance to its grown zone and the length to clear it, the near edge kept where the pod,
        at ``speed``, can still stop before it if it could before growing (see the module docstring)."""
        reach = stopping_distance(speed, self.kinematics["max_decel_mps2"])
        distance = np.maximum(pairs.vehicle_distance - pairs.zone_growth, np.minimum(pairs.vehicle_distance, reach))
        return distance, pairs.vehicle_distance + pairs.clear_length + pairs.zone_growth - distance

    def decide(self, pairs: Pairs, command: float, desired: float, speed: float, speed_source: str) -> EnvelopeStatus:
        """The envelope on every pair and the pod's one cap: the slowest, a committed pod clearing
        (:func:`chicken_traffic.safety.slowest_per_agent`); the binding pair describes it. ``speed`` is the pod's,
        from ``speed_source`` (``odometry`` or ``commanded``)."""
        speed = speed if speed >= MIN_SPEED_MPS else 0.0
        distance, clear = self.zone(pairs, speed)
        decided = envelope(command, desired, distance, clear, speed, pairs.near, pairs.far, pairs.walk, self.pedestrian_fast_speed,
                           **self.kinematics)
        committed = decided.state == COMMITTED
        caps = np.where(committed & ~pairs.trusted, np.minimum(decided.cap, command), decided.cap)  # goes on, no faster
        cap = slowest_per_agent(np.zeros(len(pairs), dtype=int), caps, committed & pairs.trusted, decided.pedestrian_inside)[0]
        i = _binding(caps, decided.state, cap)
        state = str(decided.state[i])
        return EnvelopeStatus(
            state=state, cap_mps=float(cap), message=f"{state} for pedestrian {pairs.track[i]}: {DESCRIPTIONS[state]}",
            clears=bool(committed[i] & pairs.trusted[i]),
            track=str(pairs.track[i]), vehicle_distance_m=_number(distance[i]), clear_length_m=_number(clear[i]),
            pedestrian_near_m=_number(pairs.near[i]), pedestrian_far_m=_number(pairs.far[i]),
            pedestrian_inside=bool(decided.pedestrian_inside[i]), can_stop=bool(decided.can_stop[i]), stale=bool(pairs.stale[i]),
            vehicle_speed_mps=float(speed), speed_source=speed_source, pairs=len(pairs),
        )


def _binding(caps: np.ndarray, states: np.ndarray, cap: float) -> int:
    """The pair that sets ``cap``: of those capped at it, the one in the most constrained state."""
    return int(max(np.flatnonzero(caps == cap), key=lambda i: STATES.index(states[i])))


def _number(value: float) -> float | None:
    """A finite float, or None (JSON has no NaN that compares equal)."""
    return float(value) if math.isfinite(value) else None
