"""The paper's filtering: interesting states, inferred actions, the first 2 m and the final box."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
from chicken_traffic.fit.observations import Observations
from chicken_traffic.fit.settings import _settings



def filter_observations(observations: Observations, config: Mapping[str, Any] | None = None) -> tuple[Observations, dict[str, int]]:
    """The paper's filtering, in its order; returns the kept rows and how many each step removed.

    1. ``first_2m``: rows within ``skip_first_m`` of the crossing's first observed distance
       (pedestrians accelerating);
    2. ``final_box_repeats``: in the crossing's final (nearest) observed box, all rows after the
       first (a pedestrian waiting there would add yields);
    3. ``not_interesting``: rows where no game was played;
    4. ``no_prediction``: fitted state n < 2, the crash cells where the model predicts nothing;
    5. ``action_unknown``: rows whose action could not be read or inferred.
    """
    settings = _settings(config)
    counts = {"recorded": len(observations)}
    ids = observations.crossing_ids()
    distance = observations.pedestrian_distance_m
    start = _first_per_group(ids, distance)
    keep = ~(np.isfinite(distance) & (start[ids] - distance < settings["skip_first_m"] - 1e-9))
    counts["first_2m"] = int(np.sum(~keep))
    kept = observations.take(keep)

    ids = kept.crossing_ids()
    final_box = np.full(ids.max() + 1 if len(ids) else 0, np.iinfo(np.int64).max)
    np.minimum.at(final_box, ids, np.where(kept.pedestrian_boxes >= 0, kept.pedestrian_boxes, np.iinfo(np.int64).max))
    in_final = kept.pedestrian_boxes == final_box[ids]
    first_in_final = np.zeros(len(kept), dtype=bool)
    rows = np.flatnonzero(in_final)
    _, first = np.unique(ids[rows], return_index=True)
    first_in_final[rows[first]] = True
    keep = ~in_final | first_in_final
    counts["final_box_repeats"] = int(np.sum(~keep))
    kept = kept.take(keep)

    counts["not_interesting"] = int(np.sum(~kept.interesting))
    kept = kept.take(kept.interesting)
    state = fitted_state(kept, settings["state"])
    counts["no_prediction"] = int(np.sum(state < 2))
    kept = kept.take(state >= 2)
    counts["action_unknown"] = int(np.sum(~kept.action_known))
    kept = kept.take(kept.action_known)
    counts["kept"] = len(kept)
    return kept, counts


def _first_per_group(ids: np.ndarray, values: np.ndarray) -> np.ndarray:
    """The first finite value of each group (rows are in time order); NaN for none."""
    first = np.full(ids.max() + 1 if len(ids) else 0, np.nan)
    rows = np.flatnonzero(np.isfinite(values))
    groups, earliest = np.unique(ids[rows], return_index=True)
    first[groups] = values[rows[earliest]]
    return first


def fitted_state(observations: Observations, state: str = "pedestrian") -> np.ndarray:
    """n of the diagonal state (n, n) each observation is fitted at.

    ``"pedestrian"``: the pedestrian's box count (the paper's fit). ``"game"``: the state the
    decision module played, ``max(min(vehicle, pedestrian boxes), 2)``, from ``game_boxes`` when
    recorded.
    """
    if state == "pedestrian":
        return observations.pedestrian_boxes
    both = (observations.vehicle_boxes >= 0) & (observations.pedestrian_boxes >= 0)
    computed = np.where(both, np.maximum(np.minimum(observations.vehicle_boxes, observations.pedestrian_boxes), 2), -1)
    return np.where(observations.game_boxes >= 0, observations.game_boxes, computed)
