"""The default observation: highway-env's kinematics observation plus the ego's game state."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from highway_env.envs.common.observation import KinematicObservation, ObservationType

from chicken_traffic.highway.games import GAME_FEATURES


class ChickenObservation(ObservationType):
    """``Dict(kinematics=Box(vehicles_count, len(features)), game=Box(7,))``, both float32.

    ``kinematics`` is highway-env's :class:`KinematicObservation` with every option it takes
    (pedestrians are road objects and appear in it as rows with their velocity); ``game`` is
    :data:`~chicken_traffic.highway.games.GAME_FEATURES` of the ego's nearest conflict:
    conflict and interesting flags (0/1), the ego's and the pedestrian's boxes to the conflict
    point, the game state ``n`` and both yield probabilities (0 when no game is played).
    """

    def __init__(self, env, max_boxes: int = 2000, **kinematics: Any) -> None:
        super().__init__(env)
        self.kinematics = KinematicObservation(env, **kinematics)
        self.max_boxes = max_boxes

    def space(self) -> spaces.Dict:
        high = np.array([1, 1, self.max_boxes, self.max_boxes, self.max_boxes, 1, 1], dtype=np.float32)
        return spaces.Dict({"kinematics": self.kinematics.space(),
                            "game": spaces.Box(low=np.zeros(len(GAME_FEATURES), dtype=np.float32), high=high, dtype=np.float32)})

    def observe(self) -> dict[str, np.ndarray]:
        return {"kinematics": self.kinematics.observe(), "game": self.env.game_state()}
