"""Roll out three ego policies in ``chicken_traffic/Crosswalk-v0`` and compare them.

Policies (the ego is the game's vehicle; pedestrians and IDM traffic play Chicken in all runs):

- ``chicken``: in a game, SLOW with the ego's equilibrium yield probability (from the
  observation's game state), else FAST: what the pod's controller does;
- ``always-yield``: SLOW whenever a game is played, else FAST;
- ``never-yield``: always FAST.

Each policy runs under each ``--safety`` mode (``envelope``: the safety envelope caps the traffic
and shields the ego; ``none``: the paper's pure model; ``both``, the default, runs both). Episode
``i`` of every policy and mode starts from the same scene (reset seed ``seed + i``). Writes to
``--out`` (default ``results/highway``): ``episodes.csv`` (one row per episode), ``summary.csv``
and ``summary.json`` (per mode and policy: mean return, delay, the share of episodes through the
crosswalk, crash rate and contacts by fault per encounter, emergency stops and envelope brakes,
the traffic's contacts and mean speed), ``summary.{png,svg}``, and ``episode.gif`` (one chicken
episode under the first mode). Ctrl-C stops early: what was collected is written, marked
``"complete": false``.

Run: ``.venv/bin/python examples/highway_rollout.py --episodes 300``
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

from chicken_traffic.cli import report_missing_extras

POLICIES = ("chicken", "always-yield", "never-yield")
SAFETY_MODES = ("envelope", "none")
GIF_FRAME_STEP = 3
"""Keep every third simulation frame in the GIF (5 frames a second of real time at 15 Hz)."""
SAFETY_COUNTS = tuple(f"{role}_{name}" for role in ("ego", "traffic") for name in (
    "collisions_vehicle_at_fault", "collisions_pedestrian_caused", "emergency_stops", "envelope_brakes"))
"""The episode's envelope counts from ``info`` (see ``chicken_traffic.highway.envelope``)."""
FIELDS = ("safety", "policy", "episode", "seed", "return", "delay", "crashed", "passed", "steps", "game_steps", "slow_steps",
          "traffic_speed", *SAFETY_COUNTS)
SUMMARY_FIELDS = ("safety", "policy", "episodes", "mean_return", "return_sem", "mean_delay_s", "through_rate", "crash_rate",
                  "ego_at_fault_rate", "ego_pedestrian_caused_rate", "ego_emergency_stops", "ego_envelope_brakes",
                  "traffic_at_fault", "traffic_pedestrian_caused", "traffic_emergency_stops", "traffic_speed_mps")


def policy_function(name: str, rng: np.random.Generator) -> Callable[[dict], int]:
    """The ego policy ``name`` as observation -> action (0 FAST, 1 SLOW)."""
    from chicken_traffic.highway.games import GAME_FEATURES

    interesting, own_yield = GAME_FEATURES.index("interesting"), GAME_FEATURES.index("vehicle_yield_prob")

    def chicken(obs: dict) -> int:
        game = obs["game"]
        return int(game[interesting] > 0 and rng.random() < game[own_yield])

    def always_yield(obs: dict) -> int:
        return int(obs["game"][interesting] > 0)

    def never_yield(obs: dict) -> int:
        return 0

    return {"chicken": chicken, "always-yield": always_yield, "never-yield": never_yield}[name]


def run_episode(env, policy: Callable[[dict], int], seed: int, frames: list | None = None) -> dict:
    """One episode; its return, delay (s lost against FAST all the way), crash, counts, the traffic's
    mean speed over the steps (m/s) and the envelope's counts."""
    obs, info = env.reset(seed=seed)
    total, steps, game_steps, slow_steps, traffic_speeds = 0.0, 0, 0, 0, []
    done = False
    while not done:
        action = policy(obs)
        game_steps += int(obs["game"][1] > 0)
        slow_steps += action
        obs, reward, terminated, truncated, info = env.step(action)
        total, steps, done = total + reward, steps + 1, terminated or truncated
        traffic_speeds.append(info["traffic_speed"])
        if frames is not None:
            frames.append(env.render())
    return {"return": total, "delay": info["delay"], "crashed": bool(info["crashed"]), "passed": bool(info["passed"]),
            "steps": steps, "game_steps": game_steps, "slow_steps": slow_steps,
            "traffic_speed": float(np.nanmean(traffic_speeds)) if np.isfinite(traffic_speeds).any() else float("nan"),
            **{name: info[name] for name in SAFETY_COUNTS}}


def summarise(rows: list[dict]) -> list[dict]:
    """Per safety mode and policy: episodes, mean return (and its standard error), mean delay of the
    episodes that passed without a crash, the share that passed without a crash, and per episode
    (= per encounter: each starts with a pedestrian timed to meet the ego) the ego's crash rate,
    its contacts with pedestrians by fault, emergency stops and envelope brakes, the traffic's
    contacts, emergency stops and mean speed."""
    summary = []
    for safety in SAFETY_MODES:
        for name in POLICIES:
            mine = [r for r in rows if r["policy"] == name and r["safety"] == safety]
            if not mine:
                continue
            returns = np.array([r["return"] for r in mine])
            delays = [r["delay"] for r in mine if r["passed"] and not r["crashed"]]

            def mean(key: str) -> float:
                return float(np.nanmean([float(r[key]) for r in mine]))

            summary.append({"safety": safety, "policy": name, "episodes": len(mine), "mean_return": float(returns.mean()),
                            "return_sem": float(returns.std(ddof=1) / np.sqrt(len(mine))) if len(mine) > 1 else float("nan"),
                            "mean_delay_s": float(np.mean(delays)) if delays else float("nan"),
                            "through_rate": len(delays) / len(mine), "crash_rate": mean("crashed"),
                            "ego_at_fault_rate": mean("ego_collisions_vehicle_at_fault"),
                            "ego_pedestrian_caused_rate": mean("ego_collisions_pedestrian_caused"),
                            "ego_emergency_stops": mean("ego_emergency_stops"), "ego_envelope_brakes": mean("ego_envelope_brakes"),
                            "traffic_at_fault": mean("traffic_collisions_vehicle_at_fault"),
                            "traffic_pedestrian_caused": mean("traffic_collisions_pedestrian_caused"),
                            "traffic_emergency_stops": mean("traffic_emergency_stops"), "traffic_speed_mps": mean("traffic_speed")})
    return summary


def write_results(out: Path, rows: list[dict], summary: list[dict], complete: bool, config: dict) -> None:
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "episodes.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=FIELDS)
        writer.writeheader()
        writer.writerows(rows)
    with open(out / "summary.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=SUMMARY_FIELDS)
        writer.writeheader()
        writer.writerows(summary)
    (out / "summary.json").write_text(json.dumps({"complete": complete, "config": config, "summary": summary}, indent=2, default=str))
    if summary:
        plot_summary(summary, out / "summary", complete)


def plot_summary(summary: list[dict], out_stem: Path, complete: bool) -> None:
    from chicken_traffic.plotting import pyplot, save_figure

    plt = pyplot()
    figure, axes = plt.subplots(1, 3, figsize=(11, 3.6))
    names = [f"{s['policy']}\n{s['safety']}" for s in summary]
    colours = {"chicken": "tab:orange", "always-yield": "tab:blue", "never-yield": "tab:red"}
    for ax, key, label in zip(axes, ("mean_return", "mean_delay_s", "crash_rate"), ("mean return (s)", "mean delay (s)", "crash rate per encounter"), strict=True):
        ax.bar(names, [s[key] for s in summary], color=[colours[s["policy"]] for s in summary],
               yerr=[s["return_sem"] for s in summary] if key == "mean_return" else None)
        ax.set_title(label)
        ax.tick_params(axis="x", labelrotation=30, labelsize=7)
    figure.suptitle(f"Crosswalk-v0, {summary[0]['episodes']} episodes per policy and safety mode" + ("" if complete else " (INCOMPLETE)"))
    figure.tight_layout()
    save_figure(figure, out_stem)


def print_table(summary: list[dict], complete: bool) -> None:
    print("| safety | policy | episodes | mean return (s) | ego delay (s) | ego through | ego crash rate | ego contacts: at fault / "
          "pedestrian-caused | ego emergency stops | ego envelope brakes | traffic contacts: at fault / pedestrian-caused | "
          "traffic emergency stops | traffic speed (m/s) |" + ("" if complete else "  INCOMPLETE"))
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for s in summary:
        print(f"| {s['safety']} | {s['policy']} | {s['episodes']} | {s['mean_return']:.2f} ± {s['return_sem']:.2f} | {s['mean_delay_s']:.2f} | "
              f"{s['through_rate']:.3f} | {s['crash_rate']:.3f} | {s['ego_at_fault_rate']:.3f} / {s['ego_pedestrian_caused_rate']:.3f} | "
              f"{s['ego_emergency_stops']:.3f} | {s['ego_envelope_brakes']:.2f} | {s['traffic_at_fault']:.3f} / {s['traffic_pedestrian_caused']:.3f} | "
              f"{s['traffic_emergency_stops']:.3f} | {s['traffic_speed_mps']:.2f} |")


class FrameRecorder:
    """Collects the frames highway-env draws between two decisions (the hook its RecordVideo uses)."""

    def __init__(self, env) -> None:
        self.env, self.frames = env, []
        env.unwrapped.set_record_video_wrapper(self)

    def _capture_frame(self) -> None:
        self.frames.append(self.env.render())


def save_gif(frames: list[np.ndarray], path: Path, fps: int) -> None:
    from PIL import Image

    images = [Image.fromarray(frame) for frame in frames]
    images[0].save(path, save_all=True, append_images=images[1:], duration=int(1000 / fps), loop=0)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=100, help="episodes per policy (default 100)")
    parser.add_argument("--seed", type=int, default=0, help="seed of episode 0; episode i uses seed + i")
    parser.add_argument("--out", type=Path, default=Path("results/highway"))
    parser.add_argument("--safety", choices=(*SAFETY_MODES, "both"), default="both", help="the safety mode(s) to run (default both)")
    parser.add_argument("--no-gif", action="store_true", help="skip the GIF of one chicken episode")
    args = parser.parse_args(argv)
    if args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    os.environ.setdefault("SDL_AUDIODRIVER", "dummy")

    import gymnasium
    from tqdm import tqdm

    import chicken_traffic  # noqa: F401  registers chicken_traffic/Crosswalk-v0

    modes = SAFETY_MODES if args.safety == "both" else (args.safety,)
    envs = {mode: gymnasium.make("chicken_traffic/Crosswalk-v0", config={"safety": mode}) for mode in modes}
    config = {key: value for key, value in envs[modes[0]].unwrapped.config.items() if key != "safety"}
    config["safety"] = list(modes)
    rows: list[dict] = []
    complete = False
    try:
        with tqdm(total=args.episodes * len(POLICIES) * len(modes), desc="episodes", file=sys.stderr) as bar:
            for mode, env in envs.items():
                for name in POLICIES:
                    policy = policy_function(name, np.random.default_rng(args.seed))
                    for episode in range(args.episodes):
                        seed = args.seed + episode
                        rows.append({"safety": mode, "policy": name, "episode": episode, "seed": seed, **run_episode(env, policy, seed)})
                        bar.update()
        complete = True
    except KeyboardInterrupt:
        print("interrupted: writing the episodes collected so far (marked incomplete)", file=sys.stderr)
    summary = summarise(rows)
    write_results(args.out, rows, summary, complete, config)
    print_table(summary, complete)
    if complete and not args.no_gif:
        gif_env = gymnasium.make("chicken_traffic/Crosswalk-v0", render_mode="rgb_array", config={"safety": modes[0]})
        recorder = FrameRecorder(gif_env)
        run_episode(gif_env, policy_function("chicken", np.random.default_rng(args.seed)), args.seed, recorder.frames)
        frames_per_second = gif_env.unwrapped.config["simulation_frequency"] // GIF_FRAME_STEP
        save_gif(recorder.frames[::GIF_FRAME_STEP], args.out / "episode.gif", fps=frames_per_second)
        gif_env.close()
    print(f"wrote {args.out}/", file=sys.stderr)
    return 0 if complete else 130


if __name__ == "__main__":
    sys.exit(report_missing_extras("highway_rollout.py", main))  # without the [highway] extra: one line naming it
