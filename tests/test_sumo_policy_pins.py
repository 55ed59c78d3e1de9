"""Pins of the SUMO vehicle policies (issue 15): each rule's command by hand, the documented
boundaries of ``ttc-margin`` and ``yielding_speed``, NaN as stop, and two behaviours in real SUMO
(libsumo): a vehicle in several pairs takes the slowest pair's command, and a non-default
``slow_multiplier`` is the speed SLOW drives at.

Every expected number is worked out in the comment next to it from the documented rule (the module
docstring of ``chicken_traffic.sumo.policies`` and the scenario's ``[ttc_margin]`` defaults), not
from the implementation's output.
"""

from __future__ import annotations

import csv
import dataclasses
import math
from collections import defaultdict
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from chicken_traffic.controller import ChickenController
from chicken_traffic.sumo import policies
from chicken_traffic.sumo.runner import Run
from chicken_traffic.sumo.scenario import Scenario, default_config, load_scenario, validate

NAN = float("nan")
DESIRED = 13.89
"""The crosswalk net's 50 km/h, the scenarios' FAST."""


def scenario(**changes: Any) -> Scenario:
    """The default scenario on the crosswalk net (decel 4.5 m/s^2, decision period 0.5 s, Autoware's
    ttc-margin defaults)."""
    config = default_config()
    config["vehicles"]["routes"], config["pedestrians"]["routes"] = [["WC", "CE"]], [["SC", "CN"]]
    return Scenario(None, validate(config)).with_overrides(**changes)


def rule(name: str, pairs: dict[str, Any], multiplier: Any = 1.0, sc: Scenario | None = None) -> np.ndarray:
    """The policy's command for each pair, through the registry as the runner calls it."""
    columns = {key: np.asarray(value, dtype=float) for key, value in pairs.items()}
    return policies.VEHICLE_POLICIES[name].rule(columns, np.asarray(multiplier, dtype=float), sc or scenario())


def ttc_passes(dv: float, v: float, dp: float, p: float, stopped: float = 0.0, **changes: float) -> bool:
    """``ttc_margin_passes`` for one pair with the scenario's defaults: stop distance 3 m, minimum
    speeds 1.38 / 1.39 m/s, margins first 4 s, later 13 s, additional 0.5 s, standing below 0.25 m/s."""
    settings_ = {**default_config()["ttc_margin"], **changes}
    return bool(policies.ttc_margin_passes(np.array(dv), np.array(v), np.array(dp), np.array(p), np.array(stopped), settings_))


# -- chicken: FAST = desired, SLOW = desired * slow_multiplier; the multiplier clipped to [0, 1], NaN stops


def test_chicken_commands_the_desired_speed_times_the_multiplier_nan_and_junk_stop() -> None:
    """The module table: FAST = desired, SLOW = desired * slow_multiplier, for any slow_multiplier
    (0.3 here, not only the default 0.5); multipliers clipped to [0, 1]; NaN counts as 0 (stop)."""
    multiplier = [1.0, 0.5, 0.3, NAN, 1.7, -0.2, 0.0]
    command = rule("chicken", {"vehicle_desired": [DESIRED] * 7}, multiplier)
    # 13.89, 13.89 / 2, 13.89 * 0.3 = 4.167, NaN -> 0, 1.7 -> 1, -0.2 -> 0, 0
    assert command == pytest.approx([13.89, 6.945, 4.167, 0.0, 13.89, 0.0, 0.0], abs=1e-12)


def test_modulated_speed_by_hand_and_nan_means_stop() -> None:
    """``modulated_speed`` is the chicken command: 10 m/s at 0.25 is 2.5 m/s; a NaN multiplier is
    documented as stop (0), a missing desired speed (None, NaN, negative) too."""
    assert float(policies.modulated_speed(10.0, 0.25)) == pytest.approx(2.5)
    assert float(policies.modulated_speed(10.0, NAN)) == 0.0
    assert policies.modulated_speed([10.0, None, -3.0, math.inf], 1.0).tolist() == [10.0, 0.0, 0.0, 0.0]


@settings(max_examples=60, deadline=None)
@given(desired=st.floats(0.0, 100.0), multiplier=st.floats(0.0, 1.0))
def test_chicken_command_is_the_share_of_desired_the_multiplier_says(desired: float, multiplier: float) -> None:
    """For every desired speed and every multiplier in [0, 1], the command is that share of the
    desired speed (documented: SLOW = desired * slow_multiplier); above 1 it is the desired speed."""
    low, high = rule("chicken", {"vehicle_desired": [desired, desired]}, [multiplier, 1.0 + multiplier])
    assert low == pytest.approx(desired * multiplier, rel=1e-12, abs=1e-300)
    assert high == desired


# -- never-yield, always-yield, ttc-margin through the registry


def test_never_yield_commands_the_desired_speed_whatever_the_game_says() -> None:
    """Always the desired speed (the multiplier plays no part); bad desired speeds stop."""
    command = rule("never-yield", {"vehicle_desired": [13.89, 5.0, NAN, -1.0, math.inf]}, [0.0, 0.5, 1.0, 1.0, 1.0])
    assert command.tolist() == [13.89, 5.0, 0.0, 0.0, 0.0]


def test_always_yield_brakes_to_stand_a_metre_before_the_crossings_zone() -> None:
    """``yielding_speed`` of the distance to the zone (vehicle distance minus ``zone_before``), with
    the scenario's decel and decision period. Worked by hand from v * T + v^2 / (2 a) = room:

    - distance 30 - zone 2 = 28 m, room 27 m, a 4.5, T 0.5: v * 0.5 + v^2 / 9 = 27 -> v = 13.5
      (13.5 * 0.5 + 182.25 / 9 = 6.75 + 20.25 = 27), below desired 20;
    - the same with desired 10: capped at 10;
    - distance 5 - zone 6 = -1: the front is on the zone already, it clears at the desired speed.
    """
    pairs = {"vehicle_desired": [20.0, 10.0, 12.0], "vehicle_distance": [30.0, 30.0, 5.0], "zone_before": [2.0, 2.0, 6.0]}
    assert rule("always-yield", pairs, [1.0, 1.0, 1.0]) == pytest.approx([13.5, 10.0, 12.0])


def test_always_yield_uses_the_scenarios_decel_and_decision_period() -> None:
    """decel 2 m/s^2, T 0.5 s, room 6 m: v * 0.5 + v^2 / 4 = 6 -> v = 4 (2 + 4 = 6);
    decel 4.5, T 1 s, room 18 m: v + v^2 / 9 = 18 -> v = 9 (9 + 9 = 18)."""
    one = {"vehicle_desired": [20.0], "vehicle_distance": [9.0], "zone_before": [2.0]}
    assert rule("always-yield", one, [1.0], scenario(**{"vehicles.decel_mps2": 2.0})) == pytest.approx([4.0])
    two = {"vehicle_desired": [20.0], "vehicle_distance": [21.0], "zone_before": [2.0]}
    assert rule("always-yield", two, [1.0], scenario(decision_period_s=1.0)) == pytest.approx([9.0])


def test_ttc_margin_passes_at_the_desired_speed_and_otherwise_yields_as_always_yield() -> None:
    """Pair 0: TTC = (20 - 3) / 13.89 = 1.22 s, TTV = 20 / 1.39 = 14.4 s > 1.22 + 4.5: passes first,
    command 13.89 (the multiplier plays no part; yielding there would be 4.5 * (sqrt(0.25 + 34 / 4.5)
    - 0.5) = 10.3 m/s). Pair 1: the person 2 m away, TTV 1.44 s: yields, distance 30 - zone 2: the
    13.5 m/s of the always-yield example (desired 20)."""
    pairs = {"vehicle_desired": [13.89, 20.0], "vehicle_distance": [20.0, 30.0], "zone_before": [2.0, 2.0],
             "vehicle_speed": [13.89, 13.89], "pedestrian_distance": [20.0, 2.0], "person_speed": [1.3, 1.3],
             "vehicle_stopped_s": [0.0, 0.0]}
    assert rule("ttc-margin", pairs, [0.0, 0.0]) == pytest.approx([13.89, 13.5])


# -- ttc-margin's boundaries (Autoware's pass_judge), each side


def test_ttc_counts_from_the_stop_distance_and_never_below_zero() -> None:
    """A vehicle within the 3 m stop distance has TTC 0 (not negative, not more): with TTV = 10 / 2 =
    5 s > 0 + 4.5 s it passes first. (Were TTC 1 / 1.38 = 0.72 s it would need TTV > 5.22 s.)"""
    assert ttc_passes(2.0, 1.38, 10.0, 2.0)
    assert ttc_passes(3.0, 1.38, 10.0, 2.0)
    assert not ttc_passes(2.0, 1.38, 8.8, 2.0)  # TTV 4.4 s < 4.5 s


def test_ttv_of_a_person_on_or_past_the_conflict_point_is_zero() -> None:
    """TTV = max(0, d_p) / ...: 0 for d_p <= 0. TTC = (31 - 3) / 2 = 14 s > 0 + 13.5 s: passes after
    the person. (Were TTV 1 / 2 = 0.5 s it would need TTC > 14 s.)"""
    assert ttc_passes(31.0, 2.0, 0.0, 2.0)
    assert ttc_passes(31.0, 2.0, -1.0, 2.0)
    assert not ttc_passes(30.0, 2.0, 0.0, 2.0)  # TTC 13.5 s: not beyond the margin


def test_passing_first_needs_more_than_the_margin() -> None:
    """TTC = (13 - 3) / 2 = 5 s; TTV = 19 / 2 = 9.5 s = 5 + 4 + 0.5 exactly: not more, yield;
    TTV = 19.5 / 2 = 9.75 s: passes first."""
    assert not ttc_passes(13.0, 2.0, 19.0, 2.0)
    assert ttc_passes(13.0, 2.0, 19.5, 2.0)


def test_passing_later_needs_more_than_the_margin_plus_the_additional_margin() -> None:
    """TTV = 2 / 2 = 1 s. TTC = (32 - 3) / 2 = 14.5 s = 1 + 13 + 0.5 exactly: yield; (32.2 - 3) / 2 =
    14.6 s: passes after the person. TTC (31 - 3) / 2 = 14 s lies between 1 + 13 - 0.5 and
    1 + 13 + 0.5: the additional margin is added (not subtracted), so it yields; with a later margin
    of 12 s (1 + 12 + 0.5 = 13.5 s) it passes."""
    assert not ttc_passes(32.0, 2.0, 2.0, 2.0)
    assert ttc_passes(32.2, 2.0, 2.0, 2.0)
    assert not ttc_passes(31.0, 2.0, 2.0, 2.0)
    assert ttc_passes(31.0, 2.0, 2.0, 2.0, ego_pass_later_margin_s=12.0)


def test_a_person_walking_at_exactly_the_standing_speed_is_not_standing() -> None:
    """Slower than 0.25 m/s is standing: at 0.25 it is walking and never ignored, just below it is
    ignored once the vehicle has stood its timeout (interp(3, [1, 5], [1, 0]) = 0.5 s <= 1 s).
    TTC = (5 - 3) / 1.38 = 1.45 s, TTV = 3 / 1.39 = 2.16 s: neither margin holds."""
    assert not ttc_passes(5.0, 0.0, 3.0, 0.25, stopped=1.0)
    assert ttc_passes(5.0, 0.0, 3.0, 0.2499, stopped=1.0)


# -- yielding_speed: NaN and bad input stop


def test_a_nan_or_missing_distance_stops() -> None:
    """Documented: NaN distances stop. None (missing) reads as NaN. The finite one beside them:
    room 18 m, decel 4.5, held 1 s -> 9 m/s (9 + 81 / 9 = 18)."""
    assert float(policies.yielding_speed(10.0, NAN, 4.5)) == 0.0
    assert policies.yielding_speed(20.0, [NAN, None, 19.0], 4.5, 1.0) == pytest.approx([0.0, 0.0, 9.0])


@pytest.mark.parametrize("decel", [NAN, math.inf, -4.5, 0.0, 1e-6])
def test_no_braking_to_speak_of_stops(decel: float) -> None:
    """A deceleration that is not a number above 1e-6 m/s^2 cannot stop the vehicle anywhere: the
    command is 0 for every pair (a float array, the type SUMO's setSpeed is given)."""
    speed = policies.yielding_speed(np.array([100.0, 100.0]), np.array([1e6 + 1.0, 50.0]), decel)
    assert speed.dtype == np.float64 and speed.tolist() == [0.0, 0.0]


def test_just_above_the_braking_floor_the_braking_curve_holds() -> None:
    """2e-6 m/s^2 over 1e6 m of room (period 0): sqrt(2 * 2e-6 * 1e6) = 2 m/s."""
    assert float(policies.yielding_speed(100.0, 1e6 + 1.0, 2e-6)) == pytest.approx(2.0)


def test_huge_distances_and_decelerations_neither_overflow_nor_slow_the_vehicle() -> None:
    """Room is capped (1e9 m) so 2 room / decel cannot overflow (a RuntimeWarning is an error in
    this suite): 1e308 m away the vehicle keeps its 20 m/s. A finite but absurd 1e308 m/s^2 is
    capped too (1e6): such brakes stop within millimetres, so 50 m away it keeps 20 m/s (uncapped,
    sqrt(0.25 + 98 / 1e308) - 0.5 cancels to 0: it would stop)."""
    assert float(policies.yielding_speed(20.0, 1e308, 4.5, 0.5)) == 20.0
    assert float(policies.yielding_speed(20.0, 50.0, 1e308, 0.5)) == 20.0


# -- real SUMO (libsumo): the slowest pair decides; a non-default slow_multiplier drives the car

TWO_PEOPLE = """net = "crosswalk"
safety = "none"
duration_s = 150
lookahead_s = 20
pass_time_s = 4.0
seed = {seed}
[vehicles]
routes = [["WC", "CE"]]
per_hour = 120
arrivals = "regular"
start_distance_m = 60.0
[pedestrians]
routes = [["SC", "CN"]]
per_hour = 1440
arrivals = "regular"
start_distance_m = [4.0, 15.0]
"""
"""A car every 30 s meets people departing every 2.5 s between 4 and 15 m from the zebra: most
steps a car is in two or more live pairs, and with a 4 s pass time many of them are games."""
SLOW_MULTIPLIER = 0.3
DECEL, ACCEL, PERIOD = 4.5, 2.6, 0.5
"""The scenario's vType: braking and acceleration (m/s^2) and the decision period (s)."""


def reachable(command: float, speed: float) -> float:
    """The speed SUMO reaches half a second after ``setSpeed(command)`` from ``speed``, within the
    vType's limits (speed mode 55 keeps them): at most DECEL * PERIOD slower, ACCEL * PERIOD faster."""
    return min(max(command, speed - DECEL * PERIOD), speed + ACCEL * PERIOD)


@pytest.fixture(scope="module")
def two_people_run(tmp_path_factory: pytest.TempPathFactory) -> list[dict[str, str]]:
    """One libsumo run of chicken cars (the pure model) among assertive people, the vehicle
    controller's SLOW set to 0.3 (the scenario has no key for it: the controller is the run's own,
    with only that setting changed). Returns decisions.csv's rows."""
    out = tmp_path_factory.mktemp("two-people")
    path = out / "two-people.toml"
    path.write_text(TWO_PEOPLE.format(seed=0))
    run = Run(load_scenario(path), "chicken", "assertive", out / "run", progress=False)
    run.vehicle_controller = ChickenController(**{**dataclasses.asdict(run.vehicle_controller.config), "slow_multiplier": SLOW_MULTIPLIER})
    run.execute()
    with open(out / "run" / "decisions.csv", newline="") as handle:
        return list(csv.DictReader(handle))


def by_vehicle_step(rows: list[dict[str, str]]) -> dict[tuple[str, float], list[dict[str, str]]]:
    """The decision rows of each (vehicle, time), in the runner's pair order."""
    grouped: dict[tuple[str, float], list[dict[str, str]]] = defaultdict(list)
    for row in rows:
        grouped[row["vehicle_id"], round(float(row["time_s"]), 3)].append(row)
    return grouped


def test_slow_drives_at_a_non_default_slow_multiplier_in_sumo(two_people_run: list[dict[str, str]]) -> None:
    """With slow_multiplier 0.3 every SLOW pair commands 13.89 * 0.3 = 4.167 m/s and every FAST pair
    13.89 m/s; SUMO's cars then hold 4.167 m/s (not the default's 6.945) for many steps, and none is
    ever slower (the pure model's SLOW is the slowest it goes: assertive people never stop a car)."""
    commands: dict[str, set[float]] = defaultdict(set)
    for row in two_people_run:
        commands[row["vehicle_action"]].add(float(row["vehicle_command_mps"]))
    assert commands == {"FAST": {13.89}, "SLOW": {round(13.89 * SLOW_MULTIPLIER, 4)}}
    speeds = np.array([float(row["vehicle_speed_mps"]) for row in two_people_run])
    assert np.sum(np.abs(speeds - 4.167) < 1e-3) >= 10 and speeds.min() >= 4.167 - 1e-3


def test_a_car_in_several_pairs_drives_at_the_slowest_pairs_command_in_either_order(two_people_run: list[dict[str, str]]) -> None:
    """Each step a car in two or more live pairs reaches the slowest of their commands (within its
    limits), never another pair's: a FAST for one person never overrides another person's SLOW.
    The run holds steps where the slowest pair comes first and others behind it (a "last pair wins"
    rule would drive faster there) and steps where it comes after a FAST one ("first pair wins")."""
    grouped = by_vehicle_step(two_people_run)
    slowest_first = slowest_later = 0
    for (vehicle, time), group in grouped.items():
        after = grouped.get((vehicle, round(time + PERIOD, 3)))
        if not after or len(group) < 2:
            continue
        commands = [float(row["vehicle_command_mps"]) for row in group]
        speed = float(group[0]["vehicle_speed_mps"])
        wanted = reachable(min(commands), speed)
        assert float(after[0]["vehicle_speed_mps"]) == pytest.approx(wanted, abs=1e-3), (vehicle, time, commands)
        slowest_first += abs(reachable(commands[-1], speed) - wanted) > 0.1  # the last pair would differ
        slowest_later += abs(reachable(commands[0], speed) - wanted) > 0.1  # the first pair would differ
    assert slowest_first >= 3 and slowest_later >= 3
