"""The ego's default action type: ``Discrete(2)``, 0 = FAST, 1 = SLOW, on highway-env's ActionType."""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

import numpy as np
from gymnasium import spaces
from highway_env.envs.common.action import ActionType
from highway_env.vehicle.controller import ControlledVehicle

from chicken_traffic.errors import ChickenInputError

FAST, SLOW = 0, 1
ACTIONS = {FAST: "FAST", SLOW: "SLOW"}


def action_index(action: Any) -> int:
    """``action`` as 0 or 1: a (numpy) integer or integral float scalar; anything else is an error."""
    value = None if isinstance(action, (bool, np.bool_)) else np.asarray(action)
    if value is None or value.ndim != 0 or value.dtype.kind not in "iuf" or value.item() not in ACTIONS:
        raise ChickenInputError(f"action must be 0 (FAST) or 1 (SLOW), got {action!r}")
    return int(value.item())


class ChickenAction(ActionType):
    """FAST tracks ``fast_speed``; SLOW tracks ``slow_multiplier * fast_speed`` (highway-env's
    ControlledVehicle speed controller, lane kept).

    Invariant: the ego's target speed is always ``fast_speed`` or ``slow_multiplier * fast_speed``
    with ``slow_multiplier`` in (0, 1], never above ``fast_speed``. An action outside {0, 1}
    raises ``ChickenInputError`` and leaves the target speed unchanged.
    """

    def __init__(self, env, fast_speed: float = 10.0, slow_multiplier: float = 0.5, **kwargs: Any) -> None:
        super().__init__(env)
        if not 0 < slow_multiplier <= 1:
            raise ChickenInputError(f"slow_multiplier must be in (0, 1], got {slow_multiplier!r}")
        self.fast_speed = float(fast_speed)
        self.slow_multiplier = float(slow_multiplier)
        self.last_action = FAST

    def space(self) -> spaces.Discrete:
        return spaces.Discrete(len(ACTIONS))

    @property
    def vehicle_class(self) -> Callable:
        return functools.partial(ControlledVehicle, target_speed=self.fast_speed)

    def target_speed(self, action: Any) -> float:
        """The speed the ego tracks under ``action`` (0 FAST, 1 SLOW)."""
        return self.fast_speed * (self.slow_multiplier if action_index(action) == SLOW else 1.0)

    def act(self, action: Any) -> None:
        self.controlled_vehicle.target_speed = self.target_speed(action)
        self.last_action = action_index(action)
        self.controlled_vehicle.act()

    def get_available_actions(self) -> list[int]:
        return list(ACTIONS)
