"""Registers ``chicken_traffic/Crosswalk-v0`` with gymnasium, without importing highway-env.

Called when :mod:`chicken_traffic` is imported. gymnasium 1.x has no plugin entry points, so
registering means importing ``gymnasium.envs.registration`` (and with it gymnasium itself, about
70 ms); the entry point is a string, so highway-env and pygame load only at ``gymnasium.make``.
Without gymnasium installed nothing happens.
"""

from __future__ import annotations

ENV_ID = "chicken_traffic/Crosswalk-v0"
ENTRY_POINT = "chicken_traffic.highway.env:CrosswalkEnv"


def register_gymnasium_envs() -> bool:
    """Register the crosswalk environment once; False when gymnasium is not installed."""
    try:
        from gymnasium.envs.registration import register, registry
    except ImportError:
        return False
    if ENV_ID not in registry:
        register(id=ENV_ID, entry_point=ENTRY_POINT)
    return True
