"""chicken-traffic: Sequential Chicken for automated vehicles and pedestrians.

The core (solver and decision module) needs numpy only; the simulator and robot adapters live
in their own modules and import their heavy dependencies themselves.
"""

from chicken_traffic.controller import BatchDecision, ChickenController, ControllerConfig, Decision, agent_controllers
from chicken_traffic.errors import ChickenInputError
from chicken_traffic.highway.registration import register_gymnasium_envs
from chicken_traffic.settings import body_pass_time
from chicken_traffic.solver import X, Y, Solution, solve, solve_many, solve_table

__all__ = [
    "BatchDecision",
    "ChickenController",
    "ChickenInputError",
    "ControllerConfig",
    "Decision",
    "Solution",
    "X",
    "Y",
    "agent_controllers",
    "body_pass_time",
    "solve",
    "solve_many",
    "solve_table",
]


def __getattr__(name: str) -> str:
    """``__version__``: the installed distribution's, read from its metadata on first use (importing
    importlib.metadata on every ``import chicken_traffic`` would add to the import time)."""
    if name != "__version__":
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("chicken-traffic")
    except PackageNotFoundError:  # a source tree on sys.path, never installed
        return "unknown (not installed)"

# gymnasium.make("chicken_traffic/Crosswalk-v0") after this import; a no-op without gymnasium
register_gymnasium_envs()
