"""Settings of the reading, filtering and fitting, checked once."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from chicken_traffic.controller import PASS_TIME_LIMIT, SETTING_RANGES, VELOCITY_LIMIT
from chicken_traffic.settings import COORDINATE_LIMIT, checked_choice, checked_number, checked_pair, merged_settings, pass_time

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
    for name in ("pedestrian_box", "vehicle_box", "pedestrian_fast_speed", "vehicle_fast_speed"):  # as the decision module's
        low, high, unit = SETTING_RANGES[name]
        settings[name] = checked_number(name, settings[name], low, high, low_inclusive=True, unit=unit, kind="fit")
    settings["pass_time"] = pass_time(settings["pass_time"], boxes=tuple(settings[name] for name in (
        "vehicle_box", "vehicle_fast_speed", "pedestrian_box", "pedestrian_fast_speed")), bodies=None, high=PASS_TIME_LIMIT, kind="fit")
    settings["crossing_gap_s"] = checked_number("crossing_gap_s", settings["crossing_gap_s"], 0.0, COORDINATE_LIMIT, unit="s", kind="fit")
    settings["skip_first_m"] = checked_number("skip_first_m", settings["skip_first_m"], 0.0, COORDINATE_LIMIT, low_inclusive=True, unit="m",
                                              kind="fit")
    checked_choice("state", settings["state"], FIT_STATES, kind="fit")
    settings["u_bounds"] = checked_pair("u_bounds", settings["u_bounds"], 0.5, SETTING_RANGES["u_crash"][1], unit="s", kind="fit", strict=True)
    if settings["slow_below_m_s"] is None:
        settings["slow_below_m_s"] = settings["pedestrian_fast_speed"] * (1 + settings["slow_multiplier"]) / 2
    settings["slow_below_m_s"] = checked_number("slow_below_m_s", settings["slow_below_m_s"], 0.0, VELOCITY_LIMIT, unit="m/s", kind="fit")
    return settings
