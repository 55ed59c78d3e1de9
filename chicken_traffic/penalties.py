"""Crash penalties that differ between agents: a number, or a distribution each agent draws from once.

People differ: the paper's per-subject win rates spread by +-8%. Anywhere a penalty is configured
it may be one number for everybody or one of

- ``{distribution = "lognormal", median = 3.0, sigma = 0.8}``: ``log U ~ Normal(log median, sigma)``
  (``sigma`` of the natural log; 0 is the number ``median``);
- ``{distribution = "choice", values = [3, 100], weights = [0.7, 0.3]}``: one of ``values`` with
  probabilities proportional to ``weights`` (equal without them).

Each agent draws its own penalty once, from a generator seeded by the run's seed, its role and its
id, so that the draw does not depend on when or in which order agents appear.
"""

from __future__ import annotations

import math
import zlib
from typing import Any

import numpy as np

from chicken_traffic.errors import ChickenInputError, shown
from chicken_traffic.settings import checked_choice, checked_number

DISTRIBUTIONS = ("lognormal", "choice")
PENALTY_LIMIT = 1e7
"""The largest penalty (s) accepted in a scenario or a distribution."""
WEIGHT_LIMIT = 1e300
"""Largest weight of a choice: weights up to it sum to a finite total."""

Penalty = float | dict[str, Any]


def parse_penalty(name: str, value: Any) -> Penalty:
    """A checked penalty: a float, or a distribution as a dict of floats. ``name`` is what the error
    names (a scenario key, a config key, a CLI flag)."""
    if not isinstance(value, dict):
        return checked_number(name, value, 0.0, PENALTY_LIMIT, unit="s")
    kind = value.get("distribution")
    checked_choice(f"{name}: distribution", kind, DISTRIBUTIONS)
    expected = {"lognormal": {"distribution", "median", "sigma"}, "choice": {"distribution", "values", "weights"}}[kind]
    unknown = sorted(set(value) - expected)
    if unknown:
        raise ChickenInputError(f"{name}: unknown key(s) {', '.join(unknown)} for a {kind} distribution; allowed: {', '.join(sorted(expected))}")
    if kind == "lognormal":
        if "median" not in value or "sigma" not in value:
            raise ChickenInputError(f"{name}: a lognormal distribution needs median and sigma")
        sigma = checked_number(f"{name}: sigma", value["sigma"], 0.0, 10.0, low_inclusive=True, unit="(of the natural log)")
        return {"distribution": kind, "median": checked_number(f"{name}: median", value["median"], 0.0, PENALTY_LIMIT, unit="s"), "sigma": sigma}
    values = value.get("values")
    if not isinstance(values, list) or not values:
        raise ChickenInputError(f"{name}: a choice distribution needs a non-empty list of values, got {values!r}")
    values = [checked_number(f"{name}: values[{i}]", v, 0.0, PENALTY_LIMIT, unit="s") for i, v in enumerate(values)]
    weights = value.get("weights", [1.0] * len(values))
    if not (isinstance(weights, list) and len(weights) == len(values)):
        raise ChickenInputError(f"{name}: weights must be {len(values)} numbers (one per value), got {shown(weights)}")
    weights = [checked_number(f"{name}: weights[{i}]", w, 0.0, WEIGHT_LIMIT, low_inclusive=True) for i, w in enumerate(weights)]
    if not sum(weights) > 0:
        raise ChickenInputError(f"{name}: weights must have a positive sum, got {weights!r}")
    return {"distribution": kind, "values": values, "weights": weights}


def is_distribution(penalty: Penalty) -> bool:
    return isinstance(penalty, dict)


def typical(penalty: Penalty) -> float:
    """The number that stands for a penalty where one is needed (a controller's default table): the
    number itself, the median, or the most likely value."""
    if not is_distribution(penalty):
        return float(penalty)
    if penalty["distribution"] == "lognormal":
        return penalty["median"]
    return penalty["values"][int(np.argmax(penalty["weights"]))]


def draw_penalty(penalty: Penalty, seed: int, role: str, agent_id: str) -> float:
    """Agent ``agent_id``'s penalty: the number itself, or one draw from the distribution with a
    generator seeded by (``seed``, ``role``, ``agent_id``)."""
    if not is_distribution(penalty):
        return float(penalty)
    rng = np.random.default_rng([seed, zlib.crc32(role.encode()), zlib.crc32(agent_id.encode())])
    if penalty["distribution"] == "lognormal":
        return float(min(penalty["median"] * math.exp(penalty["sigma"] * rng.standard_normal()), PENALTY_LIMIT))
    weights = np.asarray(penalty["weights"])
    return float(penalty["values"][rng.choice(len(weights), p=weights / weights.sum())])
