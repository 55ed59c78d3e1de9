"""Scenarios: one TOML file each (``scenarios/``), validated on load against :func:`default_config`.

Every key has a default; a file sets only what differs. An unknown key, a value of the wrong type
or out of range raises one ChickenInputError naming the key and what is allowed.
"""

from __future__ import annotations

import copy
import tomllib
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

from chicken_traffic.controller import BELIEFS, PASS_TIME_LIMIT
from chicken_traffic.errors import ChickenInputError
from chicken_traffic.penalties import is_distribution, parse_penalty
from chicken_traffic.safety import ASSUMPTIONS
from chicken_traffic.settings import PASS_TIME_CHOICES, checked_bool, checked_choice, checked_integer, checked_number, checked_pair, merged_settings
from chicken_traffic.settings import pass_time as resolved_pass_time
from chicken_traffic.sumo.policies import VEHICLE_POLICIES as POLICY_REGISTRY

VEHICLE_POLICIES = tuple(POLICY_REGISTRY)
PEDESTRIAN_POLICIES = ("chicken", "sumo-default", "assertive")
DEMAND_KINDS = ("routes", "random")
ARRIVALS = ("poisson", "regular")
SAFETY_MODES = ("envelope", "none")
RIGHT_OF_WAY_MODES = ("net", "ignore")
WITHIN_REACH = ("yields", "counts", "before-zone")
KEEP_CLEAR = ("junction", "leader")
MAX_SEED = 2**31 - 1
"""SUMO's ``--seed`` is a C ``int``: a larger seed stops SUMO before it starts."""
KIND = "scenario"
_number = partial(checked_number, kind=KIND, low_inclusive=True)
_choice = partial(checked_choice, kind=KIND)


def default_config() -> dict[str, Any]:
    """Every scenario key and its default (highway-env style): the file overrides these."""
    return {
        "name": "",
        "net": "crosswalk",  # a net of sumo_nets/ or a path to a .net.xml
        "duration_s": 600.0,
        "step_length_s": 0.5,  # the controller's decision period
        "decision_period_s": 0.5,
        "seed": 0,
        "policy": "chicken",  # vehicle policy when the CLI gives none
        "chicken_share": 1.0,  # share of vehicles driven by the policy; the rest drive as SUMO does
        "lookahead_s": 10.0,  # pairs are formed when both are this close (at FAST speed) to a conflict
        # arrival-time gap below which a game is played: "boxes" (the controller's default, one box
        # at FAST: the pod's 0.5 s), "bodies" (the time the two bodies need to clear each other), or seconds
        "pass_time_s": "boxes",
        "vehicles": {
            "demand": "routes",  # "routes": per_hour on each route; "random": per_hour in total, random trips
            "per_hour": 300.0,
            "routes": [],
            "arrivals": "poisson",
            "speed_mps": 13.89,  # FAST: the desired speed (also the vType's maximum)
            "length_m": 4.5,
            "width_m": 1.8,
            "accel_mps2": 2.6,
            "decel_mps2": 4.5,  # comfortable: SUMO's own braking, the envelope's first choice
            "emergency_decel_mps2": 9.0,  # the most the brakes give: the envelope's emergency stop
            "start_distance_m": 0.0,  # > 0: depart this far before the route's first conflict
        },
        "pedestrians": {
            "demand": "routes",
            "per_hour": 300.0,
            "routes": [],
            "arrivals": "poisson",
            "speed_mps": 1.3,  # FAST: the walking speed
            "width_m": 0.48,
            "policy": "chicken",  # pedestrian policy when the CLI gives none
            "start_distance_m": [0.0, 0.0],  # > 0: start uniformly this far (min, max) from the conflict
            "paired": False,  # trials: each pedestrian departs with a vehicle, after start_delay_s
            "start_delay_s": [0.0, 0.0],
        },
        # "own": each agent plays the symmetric game with its own penalty (as the pod and the paper's
        # fit); "shared": both play the asymmetric game knowing both (chicken_traffic.agent_controllers).
        # A penalty is a number or a distribution each agent draws from once (chicken_traffic.penalties).
        "penalties": {"vehicle_s": 100.0, "pedestrian_s": 3.0, "beliefs": "own"},
        "boxes": {"vehicle_m": 7.0, "pedestrian_m": 0.65},
        # "envelope": chicken vehicles drive under the safety envelope (chicken_traffic.safety);
        # "none": the paper's pure model, the game's command as it is
        "safety": "envelope",
        "envelope": {
            "band_margin_m": 0.7,  # widens the band a vehicle sweeps across a person's path: the main delay lever
            "stop_margin_m": 1.0,  # a braking vehicle aims to stand this far before the zone
            "reaction_s": "period",  # "period": one decision period, or seconds
            "assumption": "walking",  # or "worst-case" (RSS-like): what a pedestrian may do
            "leader_gap_m": 10.0,  # acceleration to clear first is credited only with no leader this much beyond the zone
            # no entering a crossing it could not leave: "junction": a stuck leader's room beyond it, and SUMO's link
            # state inside the junction (a turn held at SUMO's internal stop on the crossing); "leader": the leader only
            "keep_clear": "junction",
        },
        # Right of way, read from the net and the signals per crossing and per step (docs/model.md):
        # "net": where vehicles have it (a priority junction's crossing, a red walk signal), a person off the
        # crossing who shows no intent to step on yields (no game, not assumed to walk in); "ignore": every
        # crossing is a zebra (the symmetric game everywhere, as before right of way was read)
        "right_of_way": {
            "mode": "net",
            "intent_speed_mps": 2.0,  # a person faster than this toward the kerb (running: a walker stops at it) ...
            "intent_time_s": 0.5,  # ... that would reach it within this time shows intent (steps on)
            "taking_cost_s": 10.0,  # added to the crash penalty of a pedestrian taking a right of way not theirs
            # "yields": a waiting person yields wherever it stands; "counts": one standing where the vehicle's
            # body can reach it (a turning body cuts the corner of the kerb) counts as in its way
            "within_reach": "yields",
        },
        # vehicle policy "ttc-margin": Autoware Universe's crosswalk module (pass_judge parameters)
        "ttc_margin": {
            "ego_pass_first_margin_s": 4.0,  # passes first when TTV > TTC + this + additional_margin_s
            "ego_pass_later_margin_s": 13.0,  # passes after when TTC > TTV + this + additional_margin_s
            "additional_margin_s": 0.5,
            "stop_distance_m": 3.0,  # TTC counts to this far before the conflict point (stop_distance_from_object)
            "min_vehicle_speed_mps": 1.38,  # speeds below these count as these in TTC and TTV
            "min_pedestrian_speed_mps": 1.39,
            "stopped_pedestrian_speed_mps": 0.25,  # slower: no intention to walk once the timeout has passed
            "no_intention_distance_m": [1.0, 5.0],  # the timeout, interpolated by the pedestrian's distance
            "no_intention_timeout_s": [1.0, 0.0],
        },
    }


def pass_time(config: dict[str, Any]) -> float:
    """The controller's ``pass_time`` for a scenario (:func:`chicken_traffic.settings.pass_time`): seconds,
    "boxes" (the controller's box default) or "bodies" (the vehicle's and the pedestrian's bodies)."""
    v, p, b = config["vehicles"], config["pedestrians"], config["boxes"]
    return resolved_pass_time(config["pass_time_s"], boxes=(b["vehicle_m"], v["speed_mps"], b["pedestrian_m"], p["speed_mps"]),
                              bodies=(v["length_m"], v["width_m"], p["width_m"], v["speed_mps"], p["speed_mps"]),
                              high=PASS_TIME_LIMIT, name="pass_time_s", kind=KIND)


@dataclass(frozen=True)
class Scenario:
    """A validated scenario: ``config`` has every key of :func:`default_config`."""

    path: Path | None
    config: dict[str, Any]

    @property
    def name(self) -> str:
        return self.config["name"] or (self.path.stem if self.path else "scenario")

    def __getitem__(self, key: str) -> Any:
        return self.config[key]

    def with_overrides(self, **changes: Any) -> Scenario:
        """A copy with top-level or ``table.key`` values replaced (validated again)."""
        config = copy.deepcopy(self.config)
        for dotted, value in changes.items():
            table, _, key = dotted.rpartition(".")
            (config[table] if table else config)[key] = value
        return Scenario(self.path, validate(config))


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario TOML file."""
    path = Path(path)
    return Scenario(path, validate(merged_settings(default_config(), read_toml(path, "scenario"), KIND)))


def read_toml(path: Path, what: str) -> dict[str, Any]:
    """The TOML file ``path`` as a dict; one error naming ``what`` it is when missing or not TOML."""
    if not path.is_file():
        raise ChickenInputError(f"{what} file {path} does not exist")
    try:
        return tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ChickenInputError(f"{what} {path} is not valid TOML: {exc}") from None


def _routes(name: str, value: Any) -> list[list[str]]:
    if not isinstance(value, list) or not all(
        isinstance(route, list) and len(route) == 2 and all(isinstance(edge, str) and edge for edge in route) for route in value
    ):
        raise ChickenInputError(f"scenario setting {name!r} must be a list of [from_edge, to_edge] pairs, got {value!r}")
    return value


def _envelope(t: dict[str, Any]) -> None:
    p = "envelope."
    for key in ("band_margin_m", "stop_margin_m", "leader_gap_m"):
        t[key] = _number(p + key, t[key], 0.0, 100.0)
    t["reaction_s"] = _number(p + "reaction_s", t["reaction_s"], 0.0, 10.0, unit="s", words=("period",))
    _choice(p + "assumption", t["assumption"], ASSUMPTIONS)
    _choice(p + "keep_clear", t["keep_clear"], KEEP_CLEAR)


def _right_of_way(t: dict[str, Any]) -> None:
    p = "right_of_way."
    _choice(p + "mode", t["mode"], RIGHT_OF_WAY_MODES)
    t["intent_speed_mps"] = _number(p + "intent_speed_mps", t["intent_speed_mps"], 0.0, 100.0)
    t["intent_time_s"] = _number(p + "intent_time_s", t["intent_time_s"], 0.0, 60.0, unit="s")
    t["taking_cost_s"] = _number(p + "taking_cost_s", t["taking_cost_s"], 0.0, 1e6, unit="s")
    _choice(p + "within_reach", t["within_reach"], WITHIN_REACH)


def _ttc_margin(t: dict[str, Any]) -> None:
    p = "ttc_margin."
    for key in ("ego_pass_first_margin_s", "ego_pass_later_margin_s", "additional_margin_s", "stop_distance_m",
                "stopped_pedestrian_speed_mps"):
        t[key] = _number(p + key, t[key], 0.0, 600.0)
    for key in ("min_vehicle_speed_mps", "min_pedestrian_speed_mps"):
        t[key] = _number(p + key, t[key], 0.0, 100.0, low_inclusive=False)
    distances, timeouts = t["no_intention_distance_m"], t["no_intention_timeout_s"]
    for key, values in (("no_intention_distance_m", distances), ("no_intention_timeout_s", timeouts)):
        if not isinstance(values, list) or not values:
            raise ChickenInputError(f"scenario setting '{p}{key}' must be a non-empty list of numbers, got {values!r}")
        t[key] = [_number(p + key, v, 0.0, 1e4) for v in values]
    if len(distances) != len(timeouts) or any(b <= a for a, b in zip(t["no_intention_distance_m"], t["no_intention_distance_m"][1:])):
        raise ChickenInputError(f"scenario settings '{p}no_intention_distance_m' (ascending) and '{p}no_intention_timeout_s' "
                                f"must be lists of the same length, got {distances!r} and {timeouts!r}")


def validate(config: dict[str, Any]) -> dict[str, Any]:
    """Check every value of a merged config; returns it with numbers as floats."""
    c = config
    if not isinstance(c["name"], str):
        raise ChickenInputError(f"scenario setting 'name' must be a string, got {c['name']!r}")
    if not (isinstance(c["net"], str) and c["net"]):
        raise ChickenInputError(f"scenario setting 'net' must be a net name or a .net.xml path, got {c['net']!r}")
    c["duration_s"] = _number("duration_s", c["duration_s"], 0.0, 86400.0, low_inclusive=False)
    c["step_length_s"] = _number("step_length_s", c["step_length_s"], 0.001, 10.0)
    steps = c["duration_s"] / c["step_length_s"]
    if steps < 1 - 1e-9 or abs(steps - round(steps)) > 1e-9 * max(1.0, steps):  # SUMO would run a different time
        raise ChickenInputError(f"scenario setting 'duration_s' must be a whole number of steps of step_length_s = "
                                f"{c['step_length_s']:g} s (at least one), got {c['duration_s']:g}")
    c["decision_period_s"] = _number("decision_period_s", c["decision_period_s"], c["step_length_s"], 60.0)
    if abs(round(c["decision_period_s"] / c["step_length_s"]) * c["step_length_s"] - c["decision_period_s"]) > 1e-9:
        raise ChickenInputError("scenario setting 'decision_period_s' must be a whole multiple of 'step_length_s'")
    checked_integer("seed", c["seed"], 0, MAX_SEED, kind=KIND)
    _choice("policy", c["policy"], VEHICLE_POLICIES)
    c["chicken_share"] = _number("chicken_share", c["chicken_share"], 0.0, 1.0)
    c["lookahead_s"] = _number("lookahead_s", c["lookahead_s"], 0.0, 600.0, low_inclusive=False)
    for table in ("vehicles", "pedestrians"):
        t, p = c[table], f"{table}."
        _choice(p + "demand", t["demand"], DEMAND_KINDS)
        _choice(p + "arrivals", t["arrivals"], ARRIVALS)
        t["per_hour"] = _number(p + "per_hour", t["per_hour"], 0.0, 1e6)
        _routes(p + "routes", t["routes"])
        t["speed_mps"] = _number(p + "speed_mps", t["speed_mps"], 0.0, 100.0, low_inclusive=False)
        t["width_m"] = _number(p + "width_m", t["width_m"], 0.0, 10.0, low_inclusive=False)
    v = c["vehicles"]
    for key in ("length_m", "accel_mps2", "decel_mps2", "emergency_decel_mps2"):
        v[key] = _number("vehicles." + key, v[key], 0.0, 100.0, low_inclusive=False)
    v["start_distance_m"] = _number("vehicles.start_distance_m", v["start_distance_m"], 0.0, 1e4)
    ped = c["pedestrians"]
    _choice("pedestrians.policy", ped["policy"], PEDESTRIAN_POLICIES)
    for key in ("start_distance_m", "start_delay_s"):
        ped[key] = list(checked_pair("pedestrians." + key, ped[key], 0.0, 1e4, low_inclusive=True, kind=KIND))
    checked_bool("pedestrians.paired", ped["paired"], kind=KIND)
    if ped["paired"] and ped["demand"] != "routes":
        raise ChickenInputError("scenario setting 'pedestrians.paired' needs pedestrians.demand = 'routes'")
    penalties = c["penalties"]
    _choice("penalties.beliefs", penalties["beliefs"], BELIEFS)
    for key in ("vehicle_s", "pedestrian_s"):
        penalties[key] = parse_penalty(f"scenario setting 'penalties.{key}'", penalties[key])
        if is_distribution(penalties[key]) and penalties["beliefs"] != "own":
            raise ChickenInputError(f"scenario setting 'penalties.{key}' is a distribution, which needs penalties.beliefs = 'own' "
                                    "(each agent plays its own symmetric game)")
    for key in ("vehicle_m", "pedestrian_m"):
        c["boxes"][key] = _number(f"boxes.{key}", c["boxes"][key], 0.0, 1e7, low_inclusive=False)
    if c["pass_time_s"] not in PASS_TIME_CHOICES:
        c["pass_time_s"] = pass_time(c)
    _ttc_margin(c["ttc_margin"])
    _choice("safety", c["safety"], SAFETY_MODES)
    _envelope(c["envelope"])
    _right_of_way(c["right_of_way"])
    if v["emergency_decel_mps2"] < v["decel_mps2"]:
        raise ChickenInputError(f"scenario setting 'vehicles.emergency_decel_mps2' must be at least vehicles.decel_mps2 "
                                f"({v['decel_mps2']:g}), got {v['emergency_decel_mps2']:g}")
    for table in ("vehicles", "pedestrians"):
        t = c[table]
        if t["demand"] == "routes" and t["per_hour"] > 0 and not t["routes"]:
            raise ChickenInputError(f"scenario setting '{table}.routes' must list [from_edge, to_edge] pairs when demand is 'routes'")
    return c
