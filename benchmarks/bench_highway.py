"""Crosswalk-v0 environment steps per second with and without pedestrians, in one process.

The baseline is the same environment with no pedestrians (IDM traffic only, no game to play);
ratios are against it. Steps include the resets of the episodes they end (random FAST/SLOW
actions). Every scene runs under the safety envelope (the default) but one, the default scene
with ``"safety": "none"``. Also times the Chicken decisions of one step alone, and the envelope's
(one decision a step; it also judges faults under ``"none"``). Run:
``.venv/bin/python benchmarks/bench_highway.py``.
"""

from __future__ import annotations

import os
import time

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")

import gymnasium
import numpy as np

import chicken_traffic  # noqa: F401  registers the environment

STEPS = 300
SCENES = {
    "no pedestrians (baseline)": {"pedestrians_count": 0, "pedestrian_rate": 0.0},
    "default: 1 pedestrian + 0.1/s": {},
    "default, safety none": {"safety": "none"},
    "crowded: 8 pedestrians + 1/s": {"pedestrians_count": 8, "pedestrian_rate": 1.0},
}


def steps_per_second(config: dict, steps: int = STEPS, repeats: int = 3) -> float:
    """Best of ``repeats`` runs of ``steps`` steps (episodes restarted as they end)."""
    env = gymnasium.make("chicken_traffic/Crosswalk-v0", config=config)
    rng = np.random.default_rng(0)
    best = np.inf
    for repeat in range(repeats):
        env.reset(seed=repeat)
        start = time.perf_counter()
        for _ in range(steps):
            _, _, terminated, truncated, _ = env.step(int(rng.integers(2)))
            if terminated or truncated:
                env.reset()
        best = min(best, time.perf_counter() - start)
    return steps / best


def decision_time(config: dict, repeats: int = 200) -> float:
    """Seconds for the Chicken decisions of one step (all pairs, both controllers) in that scene."""
    env = gymnasium.make("chicken_traffic/Crosswalk-v0", config=config).unwrapped
    env.reset(seed=0)
    start = time.perf_counter()
    for _ in range(repeats):
        env._update_games()
    return (time.perf_counter() - start) / repeats


def envelope_time(config: dict, repeats: int = 200) -> float:
    """Seconds for the envelope's decision of one step (all pairs) in that scene."""
    env = gymnasium.make("chicken_traffic/Crosswalk-v0", config=config).unwrapped
    env.reset(seed=0)
    road = env.road
    start = time.perf_counter()
    for _ in range(repeats):
        road.envelope.decide(road.vehicles, road.pedestrians, road.crosswalk)
    return (time.perf_counter() - start) / repeats


def main() -> None:
    rows = []
    baseline = None
    for name, config in SCENES.items():
        rate = steps_per_second(config)
        baseline = baseline or rate
        rows.append((name, f"{rate:,.0f}", f"{rate / baseline:.2f}x", f"{decision_time(config) * 1e3:.2f} ms",
                     f"{envelope_time(config) * 1e3:.2f} ms"))
    header = ("scene", "steps/s", "vs baseline", "games per step", "envelope per step")
    widths = [max(len(str(row[i])) for row in [header, *rows]) for i in range(len(header))]
    for row in [header, *rows]:
        print("  ".join(str(cell).ljust(width) for cell, width in zip(row, widths, strict=True)))
    print(f"(15 simulation frames per step; {STEPS} steps, best of 3)")


if __name__ == "__main__":
    main()
