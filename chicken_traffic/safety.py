"""The safety envelope beneath the game: a speed cap that keeps the option to stop (numpy only).

The game decides how early a vehicle gives way; the envelope decides how late it still may. In the
spirit of responsibility-sensitive safety (RSS) and Autoware's crosswalk module ("no stop
decision" plus emergency braking), the vehicle keeps the speed the game commands only while one
of these holds for every pedestrian it meets:

- **(a) clear first**: it clears the conflict zone before the pedestrian can enter it;
- **(b) pedestrian first**: the pedestrian, already in the band, leaves it before the vehicle can arrive;
- **(c) keep the option**: after one more reaction time at that speed it can still stop short of the
  zone at its maximum deceleration.

Otherwise it brakes: at its comfortable deceleration if that still stops it before the zone (``brake``;
it keeps the option with ``stop_margin`` to spare, and eats into that margin only when braking), else
at its maximum (``emergency``: the crash cell of the game reached
without contact, as the paper's dead-man's handle). A vehicle that can no longer stop before the zone
is ``committed``: it clears the crossing at the commanded speed instead of braking onto it, unless
the pedestrian is already in the band, when it brakes at its maximum. A vehicle already standing
in the zone (held there by a queue or the junction's right of way) that cannot clear first stays
standing (``brake`` at 0): setting off would carry its body into a person it can wait for.

Geometry, one pair at a time, along each one's own path:

- the *conflict zone* is the stretch of the vehicle's path where its body overlaps the pedestrian's
  path: ``vehicle_distance`` from the vehicle's front to its near edge (negative once the front is
  in), ``clear_length`` (the pedestrian band's extent along the vehicle's path plus the vehicle's
  length) until its back has left it;
- the *band* is the stretch of the pedestrian's path the vehicle's body sweeps:
  ``pedestrian_near`` and ``pedestrian_far`` are the pedestrian's distances to its near and far
  edges (both <= 0 once it is past), ``pedestrian_speed`` its speed along its path (negative when
  walking back).

The pedestrian assumption (``assumption``):

- ``"walking"`` (default): a pedestrian never moves toward the band faster than its FAST speed (a
  standing one may set off at any moment: standing still earns no credit); one walking inside the
  band (faster than ``standing_speed``) walks on across it at no less than ``min(its present speed,
  walk_on_fraction * FAST)`` (by default half its FAST speed: the game's SLOW); one past the band
  does not come back.
- ``"worst-case"`` (RSS-like): any pedestrian may head for the band at its FAST speed at once, from
  wherever it is, and may stop inside it: only (a) and (c) count.

Right of way (RSS: "right of way is given, not taken"): where the vehicle has it (a crossing of a
priority junction, a walk signal at red) the caller says which pedestrians *yield*: off the crossing
and showing no intent to step on. A yielding pedestrian is not assumed to walk in, under both
assumptions, so it does not slow the vehicle. One that then steps on takes a right of way that is not
theirs: the vehicle must stop if it still can (it is then an ordinary pedestrian of the assumption),
and a contact it can no longer avoid is the pedestrian's doing.

Under both, a pedestrian does not walk into a vehicle standing still (as in RSS, a car at a standstill
is not blamed for a contact; in SUMO, people who ignore vehicles walk into cars held on a crossing by
a queue or the junction's right of way, which real people walk round): ``walked_into_standing_vehicle``.

Kinematics (conservative for both SUMO's and a robot's timing): a command holds for the next
reaction time; during it the vehicle covers at most ``max(v, command)`` per second; it clears the
zone at no more than ``min(v, command)``, or accelerating at ``accel`` toward the command where the
caller credits acceleration (SUMO does so only with no close leader); braking at ``a`` from ``v``
stops within ``v**2 / (2 a)``.

Invariants (property-tested):
- ``cap`` is finite, ``0 <= cap <= desired`` (the speed the game modulates) and ``cap <= command``
  except in state ``committed``, where it holds the present speed so as not to slow onto the
  crossing; NaN inputs fail safe (they count as the worst case);
- in a 1-D kinematic simulation in which the pedestrian respects the assumption, a vehicle that
  follows the cap is never inside the conflict zone while the pedestrian is inside the band;
- a yielding pedestrian never lowers the cap below the command; one that stops yielding (steps on)
  while the vehicle can still stop (``can_stop``, one reaction time of the old command included) is
  never met in the zone either.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

FREE, KEEP_OPTION, BRAKE, EMERGENCY, COMMITTED = "free", "keep-option", "brake", "emergency", "committed"
STATES = (FREE, KEEP_OPTION, BRAKE, EMERGENCY, COMMITTED)
"""Envelope states, from least to most constrained (``committed``: past stopping, clearing)."""
ASSUMPTIONS = ("walking", "worst-case")
INFINITE_TIME = 1e9
"""Seconds standing for "never" (finite, so that comparisons and sums stay warning-free)."""
WALK_ON_FRACTION = 0.5
"""A pedestrian walking in the band is assumed to keep at least this share of its FAST speed (SLOW)."""
STANDING_SPEED_MPS = 0.1
"""A pedestrian slower than this stands: it earns no credit for walking out of the band."""
VIOLATION_TOLERANCE_MPS = 0.05
"""Speed changes smaller than this do not count as breaking the pedestrian assumption (simulators' rounding)."""
EDGE_TOLERANCE_M = 0.05
"""A yielding pedestrian this close past the band's near edge still stands at it (a band clipped to the
crossing's end begins where people wait; positions are rounded), not in it."""
DISTANCE_LIMIT, SPEED_LIMIT, MIN_FAST_SPEED = 1e6, 1e3, 1e-3
"""Inputs beyond these (m, m/s) are not measurements: they count as missing and fail safe."""


def _plausible(values: np.ndarray, limit: float) -> np.ndarray:
    return np.isfinite(values) & (np.abs(values) <= limit)


@dataclass(frozen=True)
class EnvelopeDecision:
    """The envelope's answer for K pairs, arrays of shape (K,)."""

    cap: np.ndarray
    """The speed (m/s) to command now: never above the game's command, except ``committed`` pairs,
    which hold their present speed (never above ``desired``) rather than slow onto the crossing."""
    state: np.ndarray
    """One of :data:`STATES` per pair."""
    can_stop: np.ndarray
    """The vehicle could still stop before the zone at its maximum deceleration (fault attribution)."""
    pedestrian_inside: np.ndarray
    """The pedestrian is inside the band now (or unseen, which counts the same)."""

    def __len__(self) -> int:
        return len(self.cap)


def stopping_distance(speed: np.ndarray, decel: float, lag: float = 0.0) -> np.ndarray:
    """Distance to stand still from ``speed``: ``speed * lag + speed**2 / (2 decel)``."""
    speed = np.asarray(speed, dtype=float)
    return speed * lag + speed**2 / (2.0 * decel)


def time_to_cover(distance: np.ndarray, speed: np.ndarray, target: np.ndarray, accel: np.ndarray) -> np.ndarray:
    """Seconds to cover ``distance`` starting at ``speed``, accelerating at ``accel`` up to ``target``
    (never faster than ``target``; no acceleration credit when ``accel`` is 0).

    Piecewise: with ``u0 = min(speed, target)``, ``t1 = (target - u0) / accel`` reaches ``target``
    after ``d1 = (u0 + target) t1 / 2``; a shorter distance solves ``u0 t + accel t**2 / 2 = distance``.
    :data:`INFINITE_TIME` where the vehicle never gets there (standing, no credit).
    """
    distance, target, accel = (np.asarray(a, dtype=float) for a in (distance, target, accel))
    u0 = np.minimum(speed, target)
    climbing = (accel > 0) & (target > u0)
    safe_accel = np.where(climbing, accel, 1.0)
    t1 = np.where(climbing, (target - u0) / safe_accel, 0.0)
    d1 = (u0 + target) * t1 / 2.0
    on_ramp = climbing & (distance <= d1)
    ramp_time = (np.sqrt(u0**2 + 2.0 * safe_accel * np.maximum(distance, 0.0)) - u0) / safe_accel
    cruise_speed = np.where(climbing, target, u0)
    cruise_time = np.where(cruise_speed > 0, (distance - np.where(climbing, d1, 0.0)) / np.where(cruise_speed > 0, cruise_speed, 1.0), INFINITE_TIME)
    total = np.where(on_ramp, ramp_time, t1 + cruise_time)
    return np.where(distance <= 0, 0.0, np.minimum(total, INFINITE_TIME))


def envelope(command: Any, desired: Any, vehicle_distance: Any, clear_length: Any, vehicle_speed: Any,
             pedestrian_near: Any, pedestrian_far: Any, pedestrian_speed: Any, pedestrian_fast_speed: Any, *,
             period: float, comfort_decel_mps2: float = 4.5, max_decel_mps2: float = 9.0,
             reaction_s: float | None = None, stop_margin_m: float = 1.0, standing_speed_mps: float = STANDING_SPEED_MPS,
             assumption: str = "walking", walk_on_fraction: float = WALK_ON_FRACTION, accel: Any = 0.0,
             max_accel_mps2: float = math.inf, clear_speed: Any = math.inf, pedestrian_reach: Any = None,
             pedestrian_yields: Any = False) -> EnvelopeDecision:
    """Cap the game's ``command`` (m/s), itself at most ``desired`` (the speed the game modulates),
    for each pair (see the module docstring for the rule).

    The conditions are checked at the command; where none holds, at the vehicle's present speed (the
    command it is already following: a faster draw of the game must not undo an earlier guarantee);
    where one holds there, the cap is that speed. Every array argument broadcasts to (K,).
    ``period``: the decision period (s), over which a brake lowers the speed by ``decel * period``;
    ``reaction_s`` defaults to it. ``accel``: the acceleration credited for clearing first (0: none);
    ``max_accel_mps2``: the most the vehicle can accelerate (a physical bound: how soon it can
    arrive; infinite by default, the conservative choice). ``clear_speed``: the most the vehicle will
    drive through the zone whatever it is commanded (a turn's speed limit), for clearing first.
    ``pedestrian_reach``: the pedestrian's distance to where the vehicle's body first reaches its path,
    where that lies before the band (a corner that a turning body cuts); it counts for clearing first
    only: the vehicle does not count on clearing before the pedestrian gets there (default: the band).
    ``pedestrian_yields``: the vehicle has the right of way and the pedestrian, outside the band, shows
    no intent to take it: it is not assumed to walk in (see the module docstring); a yielding one inside
    the band, or unseen, counts as ever.
    """
    if assumption not in ASSUMPTIONS:
        raise ValueError(f"assumption must be one of {', '.join(ASSUMPTIONS)}, got {assumption!r}")
    if not 0.0 < walk_on_fraction <= 1.0:
        raise ValueError(f"walk_on_fraction must be in (0, 1], got {walk_on_fraction!r}")
    arrays = np.broadcast_arrays(*(np.atleast_1d(np.asarray(a, dtype=float)) for a in (
        command, desired, vehicle_distance, clear_length, vehicle_speed, pedestrian_near, pedestrian_far,
        pedestrian_speed, pedestrian_fast_speed, accel, clear_speed)))
    command, desired, d, clear, v, near, far, walk, fast, accel, clear_speed = (np.array(a) for a in arrays)
    reach = near if pedestrian_reach is None else np.broadcast_to(np.asarray(pedestrian_reach, dtype=float), near.shape)
    reaction = period if reaction_s is None else reaction_s
    desired = np.where(np.isfinite(desired) & (desired >= 0), np.minimum(desired, SPEED_LIMIT), 0.0)
    command = np.where(np.isfinite(command) & (command >= 0), np.minimum(command, desired), 0.0)
    known = _plausible(d, DISTANCE_LIMIT) & _plausible(clear, DISTANCE_LIMIT) & _plausible(v, SPEED_LIMIT) & (v >= 0)
    # unknown vehicle state: as if standing at the zone's edge (only a stop is safe)
    d, clear, v = np.where(known, d, 0.0), np.where(known, clear, 0.0), np.where(known, v, 0.0)
    accel = np.where(_plausible(accel, SPEED_LIMIT) & (accel > 0), accel, 0.0)
    clear_speed = np.where(np.isnan(clear_speed), 0.0, np.clip(clear_speed, 0.0, SPEED_LIMIT))  # unknown: no credit
    seen = (_plausible(near, DISTANCE_LIMIT) & _plausible(far, DISTANCE_LIMIT) & _plausible(walk, SPEED_LIMIT)
            & _plausible(fast, SPEED_LIMIT) & (fast > MIN_FAST_SPEED))
    # an unseen pedestrian (NaN, absurd numbers) counts as standing in the band: the worst case
    near, far = np.where(seen, near, 0.0), np.where(seen, far, 1.0)
    reach = np.where(_plausible(reach, DISTANCE_LIMIT), np.minimum(reach, near), near)  # never later than the band
    walk, fast = np.where(seen, walk, 0.0), np.where(seen, fast, 1.0)

    # a yielding pedestrian at the band's near edge waits there (SUMO's walkers wait on the crossing's end)
    yields = np.broadcast_to(np.asarray(pedestrian_yields, dtype=bool), d.shape) & seen
    inside = (near <= np.where(yields, -EDGE_TOLERANCE_M, 0.0)) & (far > 0)
    past = far <= 0
    walking_on = walk >= max(standing_speed_mps, MIN_FAST_SPEED)  # across the band, toward its far edge
    walking = assumption == "walking"
    if walking:
        enter = np.where(past, INFINITE_TIME, np.where(inside, 0.0, np.maximum(reach, 0.0) / fast))
        walk_on = np.minimum(walk, walk_on_fraction * fast)
        leave = np.where(inside & walking_on, far / np.where(walking_on, walk_on, 1.0), INFINITE_TIME)
    else:
        enter = np.where(inside, 0.0, np.where(past, -far, np.maximum(reach, 0.0)) / fast)
        leave = np.full(len(d), INFINITE_TIME)
    enter = np.where(yields & ~inside, INFINITE_TIME, np.where(seen, enter, 0.0))
    room = d - stop_margin_m

    surge = min(max_accel_mps2, 1e6)  # how fast the speed can rise (finite, for the arithmetic)

    def holds(speed: np.ndarray) -> np.ndarray:
        """(a), (b) or (c) with ``speed`` commanded for the next reaction time."""
        fastest = np.maximum(v, np.minimum(speed, v + surge * reaction))
        clear_first = time_to_cover(d + clear, v, np.minimum(speed, clear_speed), accel) < enter
        # the earliest it can be there: a simulator may apply the next step's speed at once (SUMO does)
        arrive = time_to_cover(d, fastest, np.maximum(fastest, speed), surge)
        pedestrian_first = inside & (leave < arrive)
        keep_option = room - fastest * reaction >= stopping_distance(fastest, max_decel_mps2)
        return clear_first, pedestrian_first | keep_option

    clear_first, other = holds(command)
    cleared = d + clear <= 0
    free = known & ((seen & walking & past) | cleared | clear_first)
    hold_speed = np.minimum(command, v)
    keep_command = known & ~free & other
    keep_speed = known & ~free & ~keep_command & np.logical_or(*holds(hold_speed))

    can_stop = known & (d >= stopping_distance(v, max_decel_mps2))
    comfortable = known & (d >= stopping_distance(v, comfort_decel_mps2))  # stops before the zone, if into the margin
    standing = v < standing_speed_mps
    committed = known & ~can_stop & ~inside & ~standing  # too late to stop before the zone: clear it, do not slow onto it
    holding = comfortable | (known & ~can_stop & standing)  # stopping before the zone, or standing in it: stand
    state = np.select([free, keep_command | keep_speed, holding, committed], [FREE, KEEP_OPTION, BRAKE, COMMITTED], EMERGENCY)
    cap = np.select(
        [free | keep_command, keep_speed, holding, committed],
        [command, hold_speed, np.maximum(v - comfort_decel_mps2 * period, 0.0), np.maximum(command, np.minimum(v, desired))],
        np.maximum(v - max_decel_mps2 * period, 0.0),
    )
    cap = np.where(state == COMMITTED, cap, np.minimum(cap, command))  # a brake never exceeds a slower command
    return EnvelopeDecision(cap=cap, state=state.astype(object), can_stop=can_stop, pedestrian_inside=inside)


def breaks_assumption(across: ArrayLike, walk: ArrayLike, last_across: ArrayLike, last_walk: ArrayLike, low: ArrayLike,
                      high: ArrayLike, fast: float, assumption: str) -> np.ndarray:
    """Whether a person's step from (``last_across``, ``last_walk``) to (``across``, ``walk``) breaks the
    envelope's pedestrian assumption (see the module docstring), the band being (``low``, ``high``):
    faster than FAST toward the band; with ``"walking"`` also slowing inside the band below
    ``min(last_walk, WALK_ON_FRACTION * fast)``, or coming back into it from past it. Element-wise
    over arrays; NaN (no step before) breaks nothing but the speed rule."""
    across, walk, last_across, last_walk, low, high = (np.asarray(a, dtype=float) for a in (across, walk, last_across, last_walk, low, high))
    too_fast = walk > fast + VIOLATION_TOLERANCE_MPS
    if assumption != "walking":
        return too_fast
    inside = (low <= across) & (across < high)
    floor = np.minimum(last_walk, WALK_ON_FRACTION * fast)
    return too_fast | (inside & (last_walk >= STANDING_SPEED_MPS) & (walk < floor - VIOLATION_TOLERANCE_MPS)) | (
        (last_across >= high) & (across < high))


def walked_into_standing_vehicle(vehicle_speed: ArrayLike, last_vehicle_speed: ArrayLike) -> np.ndarray:
    """Whether a contact that begins now was the person walking into a vehicle at a standstill: the
    vehicle stands (slower than ``STANDING_SPEED_MPS``) now and stood at the step before, so it did
    not arrive onto the person. Under both assumptions that is the person's doing (RSS does not blame
    a car at a standstill); NaN (no step before) is not standing. Element-wise over arrays."""
    return (np.asarray(vehicle_speed, dtype=float) < STANDING_SPEED_MPS) & (np.asarray(last_vehicle_speed, dtype=float) < STANDING_SPEED_MPS)


def clean_multiplier(value: Any) -> np.ndarray:
    """A speed multiplier made safe, the one rule of every adapter: clipped to [0, 1], and 0 (stop)
    for anything that is not a number (NaN, None, text that does not read as one): a bad decision can
    only slow a vehicle down, and a missing one fails safe."""
    try:
        number = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return np.zeros(np.shape(value) if isinstance(value, (list, tuple, np.ndarray)) else ())
    return np.clip(np.where(np.isnan(number), 0.0, number), 0.0, 1.0)


def slowest_per_agent(agents: np.ndarray, speeds: np.ndarray, committed: np.ndarray | None = None,
                      pedestrian_inside: np.ndarray | None = None) -> dict[Any, float]:
    """One speed per agent from its pairs' speeds (NaN: the pair sets none): the slowest.

    The one exception is commitment (``committed``, the envelope's state per pair): a vehicle that
    can no longer stop before one pedestrian's zone clears it, so the pairs whose pedestrian is
    outside the band (``pedestrian_inside`` False) do not make it brake onto that crossing; a
    pedestrian inside the band still binds. Every adapter resolves several conflicts with this.
    """
    agents, speeds = np.asarray(agents), np.asarray(speeds, dtype=float)
    given = ~np.isnan(speeds)
    if committed is not None and pedestrian_inside is not None:
        committed = np.asarray(committed, dtype=bool) & given
        agent_committed = {agent for agent, flag in zip(agents.tolist(), committed.tolist()) if flag}
        clearing = np.array([agent in agent_committed for agent in agents.tolist()], dtype=bool)
        given &= ~clearing | committed | np.asarray(pedestrian_inside, dtype=bool)
    slowest: dict[Any, float] = {}
    for agent, speed in zip(agents[given].tolist(), speeds[given].tolist()):
        slowest[agent] = min(speed, slowest.get(agent, speed))
    return slowest
