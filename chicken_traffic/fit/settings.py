"""Settings of the reading, filtering and fitting, checked once."""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from chicken_traffic.errors import ChickenInputError, merged_settings

PAPER_CANDIDATES = (2.0, 3.0, 10.0, 100.0, 1e3, 1e4, 1e6)
"""The penalties (s) the paper shows in Fig. 7."""
FIT_STATES = ("pedestrian", "game")



def default_config() -> dict[str, Any]:
    """Every setting of the reading, filtering and fitting, with its default (the pod's numbers)."""
    return {
        "pedestrian_box": 0.2,  # m per pedestrian box
        "vehicle_box": 0.08,  # m per vehicle box
        "pedestrian_fast_speed": 0.4,  # m/s
        "vehicle_fast_speed": 0.2,  # m/s
        "pass_time": None,  # s; None: the decision module's default (0.5 s with these numbers)
        "slow_multiplier": 0.5,  # SLOW speed / FAST speed
        "slow_below_m_s": None,  # inferred action threshold; None: halfway between SLOW and FAST
        "skip_first_m": 2.0,  # dropped start of each crossing (pedestrians accelerating)
        "state": "pedestrian",  # n of the fitted state (n, n): "pedestrian" boxes (paper) or "game"
        "u_bounds": (0.6, 1e6),  # s; below 0.5 s nobody yields at all
        "candidates": PAPER_CANDIDATES,
        "crossing_gap_s": 2.0,  # recordings: a longer silence starts a new crossing
    }


def _settings(config: Mapping[str, Any] | None) -> dict[str, Any]:
    settings = merged_settings(default_config(), config, "fit")
    for name in ("pedestrian_box", "vehicle_box", "pedestrian_fast_speed", "vehicle_fast_speed", "crossing_gap_s"):
        if not (isinstance(settings[name], (int, float)) and 0 < settings[name] < math.inf):
            raise ChickenInputError(f"{name} must be a number > 0, got {settings[name]!r}")
    if not (isinstance(settings["skip_first_m"], (int, float)) and 0 <= settings["skip_first_m"] < math.inf):
        raise ChickenInputError(f"skip_first_m must be a distance >= 0 in metres, got {settings['skip_first_m']!r}")
    if settings["state"] not in FIT_STATES:
        raise ChickenInputError(f"state must be one of {', '.join(FIT_STATES)}, got {settings['state']!r}")
    low, high = settings["u_bounds"]
    if not 0.5 < low < high < math.inf:
        raise ChickenInputError(f"u_bounds must satisfy 0.5 < low < high < inf (s), got {settings['u_bounds']!r}")
    if settings["slow_below_m_s"] is None:
        settings["slow_below_m_s"] = settings["pedestrian_fast_speed"] * (1 + settings["slow_multiplier"]) / 2
    if not (isinstance(settings["slow_below_m_s"], (int, float)) and 0 < settings["slow_below_m_s"] < math.inf):
        raise ChickenInputError(f"slow_below_m_s must be a speed > 0 in m/s, got {settings['slow_below_m_s']!r}")
    return settings
