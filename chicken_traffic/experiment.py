"""The paper's experiment in simulation (section 2.5): subjects play Sequential Chicken with a pod.

Each subject walks ``crossings`` times towards a conflict point while the vehicle drives
orthogonally towards it. Every ``decision_period_s`` (0.5 s, as on the pod) both agents decide
with the core :class:`ChickenController` from their distances to the conflict point: the
simulated pedestrian (``role="pedestrian"``) with its own penalty ``u_crash``, the vehicle
(``role="vehicle"``) with ``vehicle_u_crash`` (100 s, as on the pod). SLOW halves an agent's
speed until the next decision.

Each player solves the *symmetric* game with its own penalty, i.e. assumes the other shares it
(the pod's controller did; the paper's fit assumes it of the pedestrians). Why: in the
asymmetric game a player's mixed-equilibrium yield probabilities are fixed by the *other*
player's penalty, so a pedestrian that knew the vehicle's 100 s would yield exactly like a
100 s pedestrian whatever its own penalty, and its penalty could not be fitted from its actions.

Layout and protocol: pedestrian start uniform in ``pedestrian_start_m`` (6-8 m), vehicle start
4.3 m; pedestrians accelerate over their first ``acceleration_m`` (from ``start_speed_factor`` of
their speed; the reason the fit drops the first 2 m) and vary their walking speed by a relative
``speed_noise`` each decision period. The crossing is won by whoever reaches the conflict point
first; arriving within the pass time of each other is a crash (the experimenter aborts, the
crossing failed: a pedestrian loss). After a pedestrian win the vehicle starts ``feedback_step_m``
closer, after a loss as much further away (within ``vehicle_start_range_m``).
"""

from __future__ import annotations

import csv
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from chicken_traffic.controller import SETTING_RANGES, VELOCITY_LIMIT, ChickenController, agent_controllers
from chicken_traffic.errors import ChickenInputError
from chicken_traffic.fit.filtering import filter_observations
from chicken_traffic.fit.observations import observations_from_columns
from chicken_traffic.penalties import draw_penalty
from chicken_traffic.solver import VALUE_LIMIT
from chicken_traffic.safety import BRAKE, EMERGENCY, EnvelopeDecision, envelope
from chicken_traffic.settings import COORDINATE_LIMIT, checked_choice, checked_integer, checked_number, checked_pair, merged_settings

OBSERVATION_COLUMNS = (
    "subject", "crossing", "time_s", "pedestrian_distance_m", "vehicle_distance_m", "pedestrian_boxes", "vehicle_boxes",
    "game_boxes", "interesting", "pedestrian_action", "vehicle_action", "pedestrian_yield_prob", "vehicle_yield_prob",
    "pedestrian_u_crash",
)
SAFETY_MODES = ("envelope", "none")
PAPER_INTERESTING_SHARE = 572 / 5773
PAPER_EMERGENCY_STOPS, PAPER_CROSSINGS = 3, 540
PAPER_PEDESTRIAN_WIN_RATE = 0.57


def default_config() -> dict[str, Any]:
    """Every setting of the simulated experiment and its default (the paper's numbers)."""
    return {
        "u_crash": 3.0,  # s, the pedestrians' penalty (the median of theirs where u_crash_sigma > 0)
        "u_crash_sigma": 0.0,  # > 0: each subject draws its own penalty, log U ~ Normal(log u_crash, sigma)
        "vehicle_u_crash": 100.0,  # s, the pod's
        "subjects": 27,
        "crossings": 20,
        "seed": 0,
        "pedestrian_start_m": (6.0, 8.0),
        "vehicle_start_m": 4.3,
        "feedback_step_m": 0.2,
        "vehicle_start_range_m": (1.0, 8.0),
        "decision_period_s": 0.5,
        "pedestrian_fast_speed": 0.4,  # m/s, walking one foot per tile
        "vehicle_fast_speed": 0.2,  # m/s, the pod's firmware limit
        "pedestrian_box": 0.2,
        "vehicle_box": 0.08,
        "slow_multiplier": 0.5,
        "acceleration_m": 2.0,
        "start_speed_factor": 0.5,
        "speed_noise": 0.1,
        "max_time_s": 120.0,
        # "envelope": the safety envelope plays the paper's dead-man's handle (a stop aborts the
        # crossing, a pedestrian loss); "none": the pure model
        "safety": "none",  # the paper's data: its handle stopped the pod 3 times in 540 crossings
        "vehicle_length_m": 1.8,  # the pod
        "vehicle_width_m": 1.0,
        "pedestrian_radius_m": 0.24,
        "band_margin_m": 0.2,
        "stop_margin_m": 0.2,
        "comfort_decel_mps2": 1.0,
        "max_decel_mps2": 2.0,
    }


_RANGES = {
    **{name: (0.0, VALUE_LIMIT, "s") for name in ("u_crash", "vehicle_u_crash")},
    **{name: (0.0, COORDINATE_LIMIT, "m") for name in ("vehicle_start_m", "feedback_step_m", "vehicle_length_m", "vehicle_width_m",
                                                       "pedestrian_radius_m")},
    **{name: (0.0, COORDINATE_LIMIT, "s") for name in ("decision_period_s", "max_time_s")},
    **{name: (0.0, VELOCITY_LIMIT, "m/s^2") for name in ("comfort_decel_mps2", "max_decel_mps2")},
    **{name: SETTING_RANGES[name] for name in ("pedestrian_fast_speed", "vehicle_fast_speed", "pedestrian_box", "vehicle_box",
                                               "slow_multiplier")},
    "start_speed_factor": (0.0, 1e3, "(of the FAST speed)"),
}
"""``(low, high, unit)`` of the numeric settings that must be > 0 (``low`` included when it is not 0)."""
_RANGES_FROM_ZERO = {"acceleration_m": (COORDINATE_LIMIT, "m"), "speed_noise": (10.0, "(relative)"), "band_margin_m": (COORDINATE_LIMIT, "m"),
                     "stop_margin_m": (COORDINATE_LIMIT, "m"), "u_crash_sigma": (10.0, "(of the natural log)")}
"""``(high, unit)`` of the numeric settings that may be 0."""


def _settings(config: Mapping[str, Any] | None) -> dict[str, Any]:
    settings = merged_settings(default_config(), config, "experiment")
    for name in ("subjects", "crossings"):
        checked_integer(name, settings[name], 1, 100000, kind="experiment")
    checked_integer("seed", settings["seed"], 0, None, kind="experiment")
    for name, (low, high, unit) in _RANGES.items():
        checked_number(name, settings[name], low, high, low_inclusive=low > 0, unit=unit, kind="experiment")
    for name, (high, unit) in _RANGES_FROM_ZERO.items():
        checked_number(name, settings[name], 0.0, high, low_inclusive=True, unit=unit, kind="experiment")
    for name in ("pedestrian_start_m", "vehicle_start_range_m"):
        checked_pair(name, settings[name], 0.0, COORDINATE_LIMIT, unit="m", kind="experiment")
    checked_choice("safety", settings["safety"], SAFETY_MODES, kind="experiment")
    return settings


@dataclass(frozen=True)
class Crossing:
    """One crossing of every subject: its decision rows and outcomes, arrays of shape (subjects,)."""

    index: int
    rows: dict[str, np.ndarray]
    pedestrian_won: np.ndarray
    crashed: np.ndarray
    vehicle_start_m: np.ndarray
    aborted: np.ndarray
    """The envelope stopped the pod (the dead-man's handle): the crossing is a pedestrian loss."""
    emergency: np.ndarray
    """... braking harder than comfortably (an emergency stop)."""


def simulate(config: Mapping[str, Any] | None = None) -> Iterator[Crossing]:
    """Play the experiment, yielding one :class:`Crossing` (all subjects at once) at a time.

    Settings are checked at once (``ChickenInputError``), before the first crossing is played.
    """
    return _crossings(_settings(config))


def _crossings(cfg: Mapping[str, Any]) -> Iterator[Crossing]:
    rng = np.random.default_rng(cfg["seed"])
    seeds = rng.integers(2**32, size=2)
    shared = {key: cfg[key] for key in ("pedestrian_fast_speed", "vehicle_fast_speed", "pedestrian_box", "vehicle_box", "slow_multiplier")}
    # each plays the symmetric game with its own penalty, as the pod and the paper's fit
    vehicle, pedestrian = agent_controllers(cfg["vehicle_u_crash"], cfg["u_crash"], beliefs="own",
                                            vehicle_seed=int(seeds[1]), pedestrian_seed=int(seeds[0]), **shared)
    vehicle_start = np.full(cfg["subjects"], float(cfg["vehicle_start_m"]))
    penalties = subject_penalties(cfg)
    for index in range(cfg["crossings"]):
        rows, arrival, aborted, emergency = _play_crossing(cfg, rng, pedestrian, vehicle, vehicle_start, index, penalties)
        pedestrian_at, vehicle_at = arrival
        both_arrived = np.isfinite(pedestrian_at) & np.isfinite(vehicle_at)
        gap = np.abs(np.where(both_arrived, pedestrian_at, 0.0) - np.where(both_arrived, vehicle_at, np.inf))
        crashed = (gap < pedestrian.config.effective_pass_time) & ~aborted
        won = (pedestrian_at < vehicle_at) & ~crashed & ~aborted
        yield Crossing(index, rows, won, crashed, vehicle_start.copy(), aborted, emergency)
        low, high = cfg["vehicle_start_range_m"]
        vehicle_start = np.clip(vehicle_start + np.where(won, -1.0, 1.0) * cfg["feedback_step_m"], low, high)


def subject_penalties(cfg: Mapping[str, Any]) -> np.ndarray | None:
    """Each subject's own penalty (s) where ``u_crash_sigma`` > 0: one lognormal draw with median
    ``u_crash`` (``chicken_traffic.penalties``, seeded by the seed and the subject); None: all ``u_crash``."""
    if cfg["u_crash_sigma"] == 0:
        return None
    spec = {"distribution": "lognormal", "median": float(cfg["u_crash"]), "sigma": float(cfg["u_crash_sigma"])}
    return np.array([draw_penalty(spec, cfg["seed"], "pedestrian", f"subject{i}") for i in range(cfg["subjects"])])


def _play_crossing(cfg: Mapping[str, Any], rng: np.random.Generator, pedestrian: ChickenController, vehicle: ChickenController,
                   vehicle_start: np.ndarray, index: int, penalties: np.ndarray | None = None
                   ) -> tuple[dict[str, np.ndarray], tuple[np.ndarray, np.ndarray], np.ndarray, np.ndarray]:
    """Step one crossing of all subjects to its end (``penalties``: each subject's own, or None for
    ``u_crash``); returns the pedestrians' decision rows, the
    (pedestrian, vehicle) arrival times at the conflict point (inf: never arrived), and which
    crossings the envelope stopped (at all, and with an emergency stop)."""
    subjects, dt = cfg["subjects"], cfg["decision_period_s"]
    start = rng.uniform(*cfg["pedestrian_start_m"], size=subjects)
    distance = np.stack([start, vehicle_start.astype(float)])  # (pedestrian, vehicle) x subjects
    arrival = np.full((2, subjects), np.inf)
    fast = np.array([[cfg["pedestrian_fast_speed"]], [cfg["vehicle_fast_speed"]]])
    speed = fast * np.array([[cfg["start_speed_factor"]], [1.0]]) * np.ones(subjects)
    aborted = np.zeros(subjects, dtype=bool)
    emergency = np.zeros(subjects, dtype=bool)
    blocks: list[dict[str, np.ndarray]] = []
    time = 0.0
    while time < cfg["max_time_s"] and not np.all(np.isfinite(arrival) | aborted):
        approaching = (distance > 0) & ~aborted
        conflict = approaching[0] & approaching[1]
        vehicle_distance, pedestrian_distance = (np.where(conflict, d, np.nan) for d in (distance[1], distance[0]))
        ped = pedestrian.decide_distances(vehicle_distance, pedestrian_distance, penalties)
        car = vehicle.decide_distances(vehicle_distance, pedestrian_distance)
        walking = approaching[0]
        own = np.full(subjects, float(cfg["u_crash"])) if penalties is None else penalties
        blocks.append(_rows(index, time, distance, ped, car, walking, cfg["pedestrian_box"], own))
        if cfg["safety"] == "envelope":
            # a stop by the envelope is the dead-man's handle: the crossing is aborted, a pedestrian loss
            state = _envelope(cfg, distance, speed, fast[1] * car.speed_multiplier).state
            stopping = ~aborted & ~np.isfinite(arrival[1]) & np.isin(state, (BRAKE, EMERGENCY))
            emergency |= stopping & (state == EMERGENCY)
            aborted |= stopping

        travelled = start - distance[0]
        warm_up = np.minimum(travelled / cfg["acceleration_m"], 1.0) if cfg["acceleration_m"] > 0 else 1.0
        pace = cfg["start_speed_factor"] + (1 - cfg["start_speed_factor"]) * warm_up
        noise = np.clip(1 + cfg["speed_noise"] * rng.standard_normal(subjects), 0.5, 1.5)
        speed = np.where(aborted, 0.0, fast * np.stack([ped.speed_multiplier * pace * noise, car.speed_multiplier]))
        moved = distance - speed * dt
        reached = approaching & (moved <= 0) & ~np.isfinite(arrival)
        arrival = np.where(reached, time + distance / np.where(speed > 0, speed, 1.0), arrival)
        distance = moved
        time += dt
    rows = {key: np.concatenate([block[key] for block in blocks]) for key in OBSERVATION_COLUMNS}
    return rows, (arrival[0], arrival[1]), aborted, emergency


def _envelope(cfg: Mapping[str, Any], distance: np.ndarray, speed: np.ndarray, command: np.ndarray) -> EnvelopeDecision:
    """The envelope's decision for each subject's pod (``chicken_traffic.safety``): the zone is the
    pedestrian's path widened by its radius plus the pod's length, the band the pod's path widened by
    half its width, the radius and ``band_margin_m`` (both centred on the conflict point)."""
    zone_half = cfg["pedestrian_radius_m"]
    band_half = cfg["vehicle_width_m"] / 2 + cfg["pedestrian_radius_m"] + cfg["band_margin_m"]
    return envelope(command, cfg["vehicle_fast_speed"], distance[1] - zone_half, 2 * zone_half + cfg["vehicle_length_m"],
                    speed[1], distance[0] - band_half, distance[0] + band_half, speed[0], cfg["pedestrian_fast_speed"],
                    period=cfg["decision_period_s"], comfort_decel_mps2=cfg["comfort_decel_mps2"],
                    max_decel_mps2=cfg["max_decel_mps2"], stop_margin_m=cfg["stop_margin_m"])


def _rows(index: int, time: float, distance: np.ndarray, ped: Any, car: Any, walking: np.ndarray, pedestrian_box: float,
          penalties: np.ndarray) -> dict[str, np.ndarray]:
    """The decision rows of the subjects still walking to the conflict point; a vehicle that
    has passed it has a negative distance and box count -1."""
    subjects = np.flatnonzero(walking)
    return {
        "subject": subjects,
        "crossing": np.full(len(subjects), index),
        "time_s": np.full(len(subjects), time),
        "pedestrian_distance_m": distance[0, subjects],
        "vehicle_distance_m": distance[1, subjects],
        "pedestrian_boxes": np.floor(distance[0, subjects] / pedestrian_box).astype(np.int64),
        "vehicle_boxes": car.vehicle_boxes[subjects],
        "game_boxes": ped.game_boxes[subjects],
        "interesting": ped.interesting[subjects],
        "pedestrian_action": ped.action[subjects],
        "vehicle_action": car.action[subjects],
        "pedestrian_yield_prob": ped.pedestrian_yield_prob[subjects],
        "vehicle_yield_prob": car.vehicle_yield_prob[subjects],
        "pedestrian_u_crash": penalties[subjects],
    }


def collect_rows(crossings: list[Crossing]) -> dict[str, np.ndarray]:
    """All decision rows of the played crossings, in the observation columns."""
    if not crossings:
        return {key: np.zeros(0) for key in OBSERVATION_COLUMNS}
    return {key: np.concatenate([c.rows[key] for c in crossings]) for key in OBSERVATION_COLUMNS}


def summarise(crossings: list[Crossing], config: Mapping[str, Any] | None = None, complete: bool = True) -> dict[str, Any]:
    """The experiment's numbers as the paper reports them, next to the paper's.

    ``interesting_share``: interesting rows left after the paper's filtering over all recorded
    rows (the paper: 572 of 5773); ``pedestrian_win_rate``: share of those interesting states
    whose crossing the pedestrian won (the paper: 57%, +-8% per subject); ``slow_share``: of
    those, the pedestrian chose SLOW (the paper: 26%).
    """
    cfg = _settings(config)
    summary: dict[str, Any] = {"complete": complete, "crossings_played": len(crossings), "settings": {k: v for k, v in cfg.items()}}
    rows = collect_rows(crossings)
    if not crossings or not len(rows["time_s"]):
        return summary
    won = np.stack([c.pedestrian_won for c in crossings])  # (crossings, subjects)
    crashed = np.stack([c.crashed for c in crossings])
    kept, counts = filter_observations(observations_from_columns(rows), {"pedestrian_box": cfg["pedestrian_box"], "vehicle_box": cfg["vehicle_box"]})
    subject, crossing = kept.subject.astype(int), kept.crossing.astype(int)
    kept_won = won[crossing, subject]
    per_subject = [kept_won[subject == s].mean() for s in np.unique(subject)]
    summary.update({
        "recorded_rows": int(len(rows["time_s"])),
        "interesting_rows": int(np.sum(rows["interesting"])),
        "interesting_share_unfiltered": float(np.mean(rows["interesting"])),
        "interesting_after_filtering": len(kept),
        "interesting_share": len(kept) / len(rows["time_s"]),
        "pedestrian_win_rate": float(kept_won.mean()) if len(kept) else None,
        "pedestrian_win_rate_sd_per_subject": float(np.std(per_subject)) if per_subject else None,
        "crossings_won_by_pedestrian": float(won.mean()),
        "crash_rate": float(crashed.mean()),
        "envelope_stops": int(np.sum([c.aborted.sum() for c in crossings])),
        "envelope_stops_per_540_crossings": float(np.mean([c.aborted.mean() for c in crossings]) * PAPER_CROSSINGS),
        "emergency_stops_per_540_crossings": float(np.mean([c.emergency.mean() for c in crossings]) * PAPER_CROSSINGS),
        "slow_share": float(kept.slow.mean()) if len(kept) else None,
        "filter_counts": counts,
        "paper": {"interesting_share": PAPER_INTERESTING_SHARE, "pedestrian_win_rate": PAPER_PEDESTRIAN_WIN_RATE,
                  "pedestrian_win_rate_sd_per_subject": 0.08, "slow_share": 150 / 572,
                  "envelope_stops_per_540_crossings": PAPER_EMERGENCY_STOPS},
    })
    return summary


def summary_text(summary: Mapping[str, Any]) -> str:
    """One line with the experiment's numbers next to the paper's (n/a where nothing was seen)."""
    def share(key: str, digits: int = 0) -> str:
        value = summary.get(key)
        return "n/a" if value is None else f"{value:.{digits}%}"

    return (f"interesting states: {share('interesting_share', 1)} of recorded rows after filtering "
            f"({share('interesting_share_unfiltered', 1)} before; paper 9.9%); pedestrian won {share('pedestrian_win_rate')} of them "
            f"(+-{share('pedestrian_win_rate_sd_per_subject')} per subject; paper 57% +-8%); SLOW in {share('slow_share')} of them "
            f"(paper 26%); crossings won {share('crossings_won_by_pedestrian')}, crashes {share('crash_rate', 1)}; "
            f"envelope stops {summary.get('envelope_stops_per_540_crossings', 0.0):.1f} per 540 crossings "
            f"({summary.get('emergency_stops_per_540_crossings', 0.0):.1f} emergency; paper: 3 by the dead-man's handle)")


def write_observations(rows: Mapping[str, np.ndarray], path: str | Path) -> None:
    """Write decision rows as the fit's observation columns: ``.csv`` or ``.parquet`` (pyarrow)."""
    path = Path(path)
    columns = {key: rows[key] for key in OBSERVATION_COLUMNS}
    if path.suffix.lower() == ".parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        pq.write_table(pa.table({k: v.tolist() for k, v in columns.items()}), path)
        return
    if path.suffix.lower() != ".csv":
        raise ChickenInputError(f"output {path} must end in .csv or .parquet")
    with path.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(OBSERVATION_COLUMNS)
        formatted = [_text(columns[key]) for key in OBSERVATION_COLUMNS]
        writer.writerows(zip(*formatted))


def _text(values: np.ndarray) -> list[str]:
    if values.dtype.kind == "f":
        return ["" if not np.isfinite(v) else f"{v:.6g}" for v in values]
    if values.dtype.kind == "b":
        return ["true" if v else "false" for v in values]
    return [str(v) for v in values]
