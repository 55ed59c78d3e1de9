"""Who plays Sequential Chicken with whom on the crosswalk, through the core decision module.

Every decision period each (vehicle, pedestrian) pair whose paths still cross ahead of both is a
conflict: the vehicle's distance is ``x_pedestrian - x_vehicle`` along its lane, the pedestrian's
is its distance to that lane's centre line along its walk (centres, in metres). One call of
``decide_distances`` on a ``role="vehicle"`` controller draws the vehicles' actions for all pairs,
one on a ``role="pedestrian"`` controller the pedestrians'. Each agent then moves at the slowest of
its interesting games' draws (the core's one rule for an agent in several conflicts,
``safety.slowest_per_agent``): SLOW if any of its games says SLOW. An agent without an interesting
conflict goes FAST. The ego *observes* one game, its most urgent: the fewest boxes left (the game
state ``n``), ties broken by the closest arrival times. (Until the core rule, every agent also
*moved* by its most urgent game only.)
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from chicken_traffic.controller import BatchDecision, Decision, agent_controllers
from chicken_traffic.safety import slowest_per_agent

GAME_FEATURES = ("conflict", "interesting", "vehicle_boxes", "pedestrian_boxes", "game_boxes", "vehicle_yield_prob", "pedestrian_yield_prob")
"""The game-state vector of the ego's nearest conflict, in this order (see :func:`game_state`)."""


@dataclass(frozen=True)
class Games:
    """The outcome of one decision period."""

    vehicle_multipliers: np.ndarray
    """(V,) speed multiplier of every vehicle: 1.0 (FAST) or ``slow_multiplier`` (SLOW)."""
    pedestrian_multipliers: np.ndarray
    """(P,) the same for every pedestrian."""
    ego: Decision | None
    """The ego's nearest conflict as seen by the vehicle controller (its action is not used)."""


def conflict_distances(vehicle_x: np.ndarray, lane_y: np.ndarray, pedestrian_xy: np.ndarray, walking_sign: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(V, P) distances of each vehicle and each pedestrian to their conflict point; NaN once passed."""
    vehicle = pedestrian_xy[None, :, 0] - vehicle_x[:, None]
    pedestrian = walking_sign[None, :] * (lane_y[:, None] - pedestrian_xy[None, :, 1])
    passed = (vehicle < 0) | (pedestrian < 0)
    return np.where(passed, np.nan, vehicle), np.where(passed, np.nan, pedestrian)


def most_urgent(owner: np.ndarray, candidates: np.ndarray, keys: tuple[np.ndarray, ...], count: int) -> np.ndarray:
    """For each of ``count`` agents, the candidate pair it owns that sorts first by ``keys``
    (``np.lexsort`` order: the last key is the primary one); -1 where it owns none."""
    chosen = np.full(count, -1)
    pairs = np.flatnonzero(candidates)
    for pair in pairs[np.lexsort(tuple(key[pairs] for key in keys))][::-1]:
        chosen[owner[pair]] = pair  # most urgent last, so it wins
    return chosen


def slowest_multipliers(owner: np.ndarray, decisions: BatchDecision, count: int) -> np.ndarray:
    """Each of ``count`` agents' speed multiplier: the slowest of the interesting games it owns
    (``safety.slowest_per_agent``), 1.0 (FAST) where it owns none."""
    slowest = slowest_per_agent(owner, np.where(decisions.interesting, decisions.speed_multiplier, np.nan))
    return np.array([slowest.get(agent, 1.0) for agent in range(count)])


class CrosswalkGames:
    """Two core controllers (vehicles' and pedestrians' draws) with the environment's settings."""

    def __init__(self, seed: int, vehicle_u_crash: float, pedestrian_u_crash: float, beliefs: str = "own", **settings: Any) -> None:
        seeds = np.random.SeedSequence(seed).generate_state(2)
        self.vehicles, self.pedestrians = agent_controllers(
            vehicle_u_crash, pedestrian_u_crash, beliefs=beliefs, vehicle_seed=int(seeds[0]), pedestrian_seed=int(seeds[1]), **settings)

    def play(self, vehicle_distance: np.ndarray, pedestrian_distance: np.ndarray, ego_index: int | None,
             vehicle_u_crash: np.ndarray | None = None, pedestrian_u_crash: np.ndarray | None = None) -> Games:
        """Decide every agent's action for the next period from the (V, P) conflict distances;
        ``vehicle_u_crash`` (V,) and ``pedestrian_u_crash`` (P,): each agent's own penalty where the
        agents differ (each plays its own symmetric game), else None."""
        count_v, count_p = vehicle_distance.shape
        if count_v * count_p == 0:
            return Games(np.ones(count_v), np.ones(count_p), None)
        flat_v, flat_p = vehicle_distance.ravel(), pedestrian_distance.ravel()
        own_v = None if vehicle_u_crash is None else np.repeat(vehicle_u_crash, count_p)
        own_p = None if pedestrian_u_crash is None else np.tile(pedestrian_u_crash, count_v)
        by_vehicle = self.vehicles.decide_distances(flat_v, flat_p, own_v)
        by_pedestrian = self.pedestrians.decide_distances(flat_v, flat_p, own_p)
        owner_v, owner_p = np.divmod(np.arange(count_v * count_p), count_p)
        gap = np.abs(by_vehicle.vehicle_time - by_vehicle.pedestrian_time)
        interesting = by_vehicle.interesting
        urgency = (gap, by_vehicle.game_boxes)
        vehicle_choice = most_urgent(owner_v, interesting, urgency, count_v)
        return Games(slowest_multipliers(owner_v, by_vehicle, count_v), slowest_multipliers(owner_p, by_pedestrian, count_p),
                     self._ego(by_vehicle, by_pedestrian, owner_v, vehicle_choice, gap, ego_index))

    @staticmethod
    def _ego(by_vehicle: BatchDecision, by_pedestrian: BatchDecision, owner_v: np.ndarray, vehicle_choice: np.ndarray,
             gap: np.ndarray, ego_index: int | None) -> Decision | None:
        """The ego's game, else its conflict closest to being one (smallest arrival gap), else None;
        with each agent's own yield probability (the two games differ with beliefs = "own")."""
        if ego_index is None:
            return None
        pair = vehicle_choice[ego_index]
        if pair < 0:
            conflicts = (owner_v == ego_index) & np.isfinite(by_vehicle.vehicle_distance)
            pair = most_urgent(owner_v, conflicts, (gap,), len(vehicle_choice))[ego_index]
        if pair < 0:
            return None
        return replace(by_vehicle[int(pair)], pedestrian_yield_prob=by_pedestrian[int(pair)].pedestrian_yield_prob)


def game_state(decision: Decision | None, max_boxes: int) -> np.ndarray:
    """The :data:`GAME_FEATURES` vector: zeros without a conflict; boxes capped at ``max_boxes``,
    game boxes and yield probabilities 0 when no game is played."""
    state = np.zeros(len(GAME_FEATURES), dtype=np.float32)
    if decision is None:
        return state
    played = decision.interesting
    state[:] = (1.0, float(played), min(decision.vehicle_boxes, max_boxes), min(decision.pedestrian_boxes, max_boxes),
                decision.game_boxes if played else 0, decision.vehicle_yield_prob if played else 0.0,
                decision.pedestrian_yield_prob if played else 0.0)
    return state
