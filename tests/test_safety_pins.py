"""The safety envelope's boundaries, each worked by hand from kinematics (issue 15).

Every expected value below comes from the rule in safety.py's module docstring and plain
kinematics worked in the comment -- the distance to stand still from v at deceleration a is
v**2 / (2 a), a command holds for one reaction time at up to that speed, a 1 m stop margin --
never from the module's own helpers. Numbers are chosen so that each boundary is exact in binary
floating point (6 m/s: 36 / 18 = 2 m at 9 m/s^2, 36 / 9 = 4 m at 4.5 m/s^2, 3 m per 0.5 s), and
each boundary is tested on both sides (``<`` against ``<=``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from chicken_traffic.safety import (BRAKE, COMMITTED, EMERGENCY, FREE, KEEP_OPTION, breaks_assumption, clean_multiplier,
                                    envelope, slowest_per_agent, stopping_distance, time_to_cover,
                                    walked_into_standing_vehicle)

CAR = dict(period=0.5, comfort_decel_mps2=4.5, max_decel_mps2=9.0, stop_margin_m=1.0)


def below(x: float) -> float:
    """The largest float below ``x``: the other side of a boundary at ``x``."""
    return float(np.nextafter(x, -math.inf))


def above(x: float) -> float:
    return float(np.nextafter(x, math.inf))


def one(command: float, d: float, v: float, near: float, far: float, walk: float = 0.0, desired: float = 20.0,
        clear: float = 6.0, fast: float = 1.3, **changes: object) -> tuple[str, float, bool]:
    """``(state, cap, can_stop)`` of one pair."""
    decision = envelope(command, desired, d, clear, v, near, far, walk, fast, **{**CAR, **changes})
    assert len(decision) == 1
    return decision.state[0], float(decision.cap[0]), bool(decision.can_stop[0])


IN_BAND = dict(near=-1.0, far=1.0, walk=0.0)
"""A pedestrian standing in the band: no clearing first, no pedestrian first; only (c) keeps the speed."""
CLOSE = dict(near=0.5, far=2.5, walk=0.0)
"""A standing pedestrian 0.5 m short of the band: it may enter after 0.5 / 1.3 = 0.38 s, before a car
6 m/s clears 2 + 6 m (1.33 s) or more; not inside, so a car past stopping is committed."""


# --- (c) keep the option: d - margin - v * reaction >= v**2 / (2 a_max) ----------------------------

def test_the_option_to_stop_holds_at_equality_and_not_below() -> None:
    """6 m/s: 1 m margin + 3 m in one 0.5 s reaction + 36 / 18 = 2 m braking at 9 m/s^2 = 6 m exactly.
    At 6 m it keeps 6 m/s; one ulp closer it must brake, comfortably (36 / 9 = 4 m <= 6 m): 6 - 4.5 * 0.5."""
    assert one(6.0, 6.0, 6.0, **IN_BAND) == (KEEP_OPTION, 6.0, True)
    assert one(6.0, below(6.0), 6.0, **IN_BAND) == (BRAKE, 3.75, True)


def test_the_reaction_time_and_the_margin_are_the_given_ones() -> None:
    """reaction_s 1 s: 1 + 6 + 2 = 9 m (not 6 m from the 0.5 s period); margin 2.5 m: 2.5 + 3 + 2 = 7.5 m."""
    assert one(6.0, 9.0, 6.0, reaction_s=1.0, **IN_BAND)[0] == KEEP_OPTION
    assert one(6.0, below(9.0), 6.0, reaction_s=1.0, **IN_BAND)[0] == BRAKE
    assert one(6.0, 7.5, 6.0, stop_margin_m=2.5, **IN_BAND)[0] == KEEP_OPTION
    assert one(6.0, below(7.5), 6.0, stop_margin_m=2.5, **IN_BAND)[0] == BRAKE


def test_the_option_is_checked_at_the_fastest_the_vehicle_can_reach_in_one_reaction_time() -> None:
    """10 m/s commanded 14 m/s, accelerating at most 2 m/s^2: within 0.5 s at most 11 m/s, so (c) needs
    1 + 11 * 0.5 + 121 / 22 = 12 m at 11 m/s^2. At 12 m the command is kept. One ulp closer the command
    fails and the present speed is held: 1 + 5 + 100 / 22 = 10.55 m <= 12 m. With no bound on the
    acceleration (the default) the command is checked at 14 m/s: 1 + 7 + 196 / 22 = 16.9 m > 12 m."""
    options = dict(max_decel_mps2=11.0, max_accel_mps2=2.0, **IN_BAND)
    assert one(14.0, 12.0, 10.0, **options) == (KEEP_OPTION, 14.0, True)
    assert one(14.0, below(12.0), 10.0, **options) == (KEEP_OPTION, 10.0, True)
    assert one(14.0, 12.0, 10.0, max_decel_mps2=11.0, **IN_BAND) == (KEEP_OPTION, 10.0, True)


# --- braking: comfortable where v**2 / (2 a_comfort) <= d, else the maximum ------------------------

def test_comfortable_braking_down_to_its_own_stopping_distance() -> None:
    """6 m/s: 36 / 9 = 4 m at 4.5 m/s^2. At 4 m: brake 6 - 4.5 * 0.5 = 3.75; closer: the maximum, 6 - 9 * 0.5."""
    assert one(6.0, 4.0, 6.0, **IN_BAND) == (BRAKE, 3.75, True)
    assert one(6.0, below(4.0), 6.0, **IN_BAND) == (EMERGENCY, 1.5, True)


def test_the_period_sets_how_much_a_brake_takes_off() -> None:
    """period 0.25 s (reaction 0.5 s given): comfortable 6 - 4.5 * 0.25 = 4.875, maximum 6 - 9 * 0.25 = 3.75."""
    assert one(6.0, 4.0, 6.0, period=0.25, reaction_s=0.5, **IN_BAND) == (BRAKE, 4.875, True)
    assert one(6.0, 3.0, 6.0, period=0.25, reaction_s=0.5, **IN_BAND) == (EMERGENCY, 3.75, True)


def test_a_brake_never_goes_below_zero_nor_above_a_slower_command() -> None:
    """2 m/s at 0.1 m under maximum braking: 2 - 4.5 < 0, so 0. A comfortable brake to 3.75 m/s with
    the game commanding 1 m/s: 1 (never faster than the command)."""
    assert one(2.0, 0.1, 2.0, **IN_BAND) == (EMERGENCY, 0.0, False)
    assert one(1.0, 4.0, 6.0, **IN_BAND) == (BRAKE, 1.0, True)


def test_able_to_stop_at_the_maximum_deceleration_holds_at_equality() -> None:
    """36 / 18 = 2 m at 9 m/s^2. At 2 m with a pedestrian just short of the band it can still stop:
    the maximum brake. One ulp closer it cannot: not yet inside, so committed, clearing at 6 m/s; with
    the pedestrian inside the band the maximum brake all the same (never clearing through a person)."""
    assert one(6.0, 2.0, 6.0, **CLOSE) == (EMERGENCY, 1.5, True)
    assert one(6.0, below(2.0), 6.0, **CLOSE) == (COMMITTED, 6.0, False)
    assert one(6.0, below(2.0), 6.0, **IN_BAND) == (EMERGENCY, 1.5, False)


def test_a_committed_vehicle_holds_its_speed_not_a_slower_command_and_never_above_desired() -> None:
    """Committed at 1 m, 6 m/s, commanded 2: holds 6 (cap above the command, as documented). At 12 m/s
    with desired 10 (12 m/s cannot stop in 1 m either): 10, never above the speed the game modulates."""
    assert one(2.0, 1.0, 6.0, desired=10.0, **CLOSE) == (COMMITTED, 6.0, False)
    assert one(2.0, 1.0, 12.0, desired=10.0, **CLOSE) == (COMMITTED, 10.0, False)
    # commanded faster than it goes (a FAST draw): the command, 8 m/s
    assert one(8.0, 1.0, 6.0, desired=10.0, **CLOSE) == (COMMITTED, 8.0, False)


def test_standing_is_below_the_standing_speed() -> None:
    """Front 1 m into the zone (cannot stop before it), 5 m to clear at 0.1 m/s without acceleration
    credit: 50 s, long after the pedestrian 0.38 s away can enter. At 0.1 m/s it is rolling, not
    standing: committed, it clears at the commanded 6 m/s. Just below 0.1 m/s it stands and stays: 0.
    With standing_speed_mps 0.2, 0.1 m/s is standing too."""
    assert one(6.0, -1.0, 0.1, **CLOSE) == (COMMITTED, 6.0, False)
    assert one(6.0, -1.0, below(0.1), **CLOSE) == (BRAKE, 0.0, False)
    assert one(6.0, -1.0, 0.1, standing_speed_mps=0.2, **CLOSE) == (BRAKE, 0.0, False)


# --- (a) clear first, strictly before the pedestrian can enter --------------------------------------

def test_clearing_first_is_strictly_before_the_pedestrian_can_enter() -> None:
    """14 + 6 m at 10 m/s: 2 s. A pedestrian 2 m from the band at FAST 1 m/s enters after 2 s: a tie is
    not first (the option is kept instead: 1 + 5 + 100 / 18 = 11.6 m <= 14 m); 1 ulp farther it is."""
    assert one(10.0, 14.0, 10.0, 2.0, 4.0, fast=1.0) == (KEEP_OPTION, 10.0, True)
    assert one(10.0, 14.0, 10.0, above(2.0), 4.0, fast=1.0) == (FREE, 10.0, True)
    assert one(10.0, 14.0, 10.0, above(2.0), 4.0, fast=1.0, assumption="worst-case") == (FREE, 10.0, True)


def test_clearing_first_at_the_slower_of_speed_and_command() -> None:
    """At 10 m/s commanded 5 it clears 20 m at 5 m/s, 4 s: after the pedestrian's 2.5 s, not first.
    At 5 m/s commanded 10 it also clears at 5 m/s without acceleration credit; with 2.5 m/s^2 credit
    it reaches 10 m/s after 2 s and 15 m, then 5 m more in 0.5 s: 2.5 s, a tie, not first; a pedestrian
    2.6 s away lets it go."""
    assert one(5.0, 14.0, 10.0, 2.5, 4.5, fast=1.0)[0] == KEEP_OPTION
    assert one(10.0, 14.0, 5.0, 2.5, 4.5, fast=1.0)[0] == KEEP_OPTION
    assert one(10.0, 14.0, 5.0, 2.5, 4.5, fast=1.0, accel=2.5)[0] == KEEP_OPTION
    assert one(10.0, 14.0, 5.0, 2.6, 4.6, fast=1.0, accel=2.5) == (FREE, 10.0, True)


def test_cleared_once_the_back_is_past_the_zone() -> None:
    """Front 6 m past the zone's near edge with a clear length of 6 m: out of it, free whatever the
    pedestrian does. 5.5 m past, its back is still in while the pedestrian stands in the band: it
    cannot stop before the zone (it is in it): the maximum brake, 6 - 4.5."""
    assert one(6.0, -6.0, 6.0, **IN_BAND) == (FREE, 6.0, False)
    assert one(6.0, -5.5, 6.0, **IN_BAND) == (EMERGENCY, 1.5, False)


def test_a_pedestrian_past_the_band_frees_only_under_walking() -> None:
    """far edge 0: past. Walking: free. Worst case: it may turn back at once (0 / 1.3 s): 10 m out at
    6 m/s the option is kept (1 + 3 + 2 = 6 m <= 10 m). far 1e-9 past 0 with near -1: inside, not past."""
    assert one(6.0, 10.0, 6.0, -2.0, 0.0) == (FREE, 6.0, True)
    assert one(6.0, 10.0, 6.0, -2.0, 0.0, assumption="worst-case") == (KEEP_OPTION, 6.0, True)
    assert one(6.0, 10.0, 6.0, -2.0, 1e-9)[0] == KEEP_OPTION
    # worst case, past by 2.6 m at FAST 1.3 m/s: 2 s to come back; the car clears 10 + 6 m in 1.6 s
    assert one(10.0, 10.0, 10.0, -5.0, -2.6, assumption="worst-case") == (FREE, 10.0, True)
    assert one(10.0, 10.0, 10.0, -5.0, -1.3, assumption="worst-case")[0] != FREE  # back after 1 s


def test_the_near_edge_itself_is_inside_the_band() -> None:
    """1 m out at 6 m/s the car cannot stop (2 m needed). A pedestrian at the near edge (0) is inside:
    the maximum brake, never clearing through a person. 1e-9 m short of it, not inside yet: committed."""
    assert one(6.0, 1.0, 6.0, 0.0, 2.0) == (EMERGENCY, 1.5, False)
    assert one(6.0, 1.0, 6.0, 1e-9, 2.0) == (COMMITTED, 6.0, False)


# --- (b) pedestrian first: out of the band strictly before the vehicle can arrive --------------------

def test_pedestrian_first_is_strictly_before_the_vehicle_arrives() -> None:
    """10 m out at 10 m/s: arrives after 1 s. Inside, walking 1 m/s (half of FAST 2 m/s: the assumed
    floor is min(1, 0.5 * 2) = 1 m/s), 1 m from leaving: out after 1 s, a tie: no credit, and (c) needs
    1 + 5 + 5.6 m > 10 m: the maximum brake (comfortable needs 100 / 9 = 11.1 m). 0.999 m: out first."""
    assert one(10.0, 10.0, 10.0, -1.0, 1.0, walk=1.0, fast=2.0) == (EMERGENCY, 5.5, True)
    assert one(10.0, 10.0, 10.0, -1.0, 0.999, walk=1.0, fast=2.0) == (KEEP_OPTION, 10.0, True)
    # worst case: no such credit
    assert one(10.0, 10.0, 10.0, -1.0, 0.999, walk=1.0, fast=2.0, assumption="worst-case")[0] == EMERGENCY


def test_the_assumed_walk_on_speed_is_the_slower_of_its_speed_and_the_fraction_of_fast() -> None:
    """Walking 1.5 m/s with FAST 2: the floor is min(1.5, 0.5 * 2) = 1 m/s, so 0.999 m takes 0.999 s
    (first), 1.2 m takes 1.2 s (not). walk_on_fraction 0.4: floor 0.8 m/s, 0.999 m takes 1.25 s (not);
    0.79 m takes 0.9875 s (first). Walking 0.5 m/s: the floor is its own 0.5 m/s, 0.499 m in 0.998 s."""
    base = dict(near=-1.0, fast=2.0)
    assert one(10.0, 10.0, 10.0, far=0.999, walk=1.5, **base)[0] == KEEP_OPTION
    assert one(10.0, 10.0, 10.0, far=1.2, walk=1.5, **base)[0] == EMERGENCY
    assert one(10.0, 10.0, 10.0, far=0.999, walk=1.5, walk_on_fraction=0.4, **base)[0] == EMERGENCY
    assert one(10.0, 10.0, 10.0, far=0.79, walk=1.5, walk_on_fraction=0.4, **base)[0] == KEEP_OPTION
    assert one(10.0, 10.0, 10.0, far=0.499, walk=0.5, **base)[0] == KEEP_OPTION
    assert one(10.0, 10.0, 10.0, far=0.501, walk=0.5, **base)[0] == EMERGENCY


def test_a_pedestrian_walks_on_from_the_standing_speed_up() -> None:
    """Walking exactly 0.1 m/s (the standing speed) counts as walking on: 0.099 m in 0.99 s < 1 s.
    Just below 0.1 m/s it stands and earns nothing. With standing_speed_mps 0.2, 0.1 m/s stands."""
    base = dict(near=-1.0, far=0.099, fast=2.0)
    assert one(10.0, 10.0, 10.0, walk=0.1, **base)[0] == KEEP_OPTION
    assert one(10.0, 10.0, 10.0, walk=below(0.1), **base)[0] == EMERGENCY
    assert one(10.0, 10.0, 10.0, walk=0.1, standing_speed_mps=0.2, **base)[0] == EMERGENCY


def test_a_pedestrian_walking_back_earns_nothing() -> None:
    """Walking at -1 m/s (back toward where it came from) is not walking across: no credit."""
    assert one(10.0, 10.0, 10.0, -1.0, 0.1, walk=-1.0, fast=2.0)[0] == EMERGENCY


# --- stale or absurd inputs fail safe --------------------------------------------------------------

FAR_AWAY = dict(near=10.0, far=12.0, walk=0.0, fast=2e-3)
"""A standing pedestrian 10 m from the band whose FAST speed is 2 mm/s: 5000 s to enter."""


def test_the_vehicle_state_is_known_up_to_the_limits() -> None:
    """1000 m/s (the speed limit) and 1e6 m (the distance limit) are measurements: 1e6 + 6 m at
    1000 m/s clears in 1000 s, before the pedestrian's 5000 s: free. Just beyond either, or a speed
    just below 0, it is unknown: only a stop is safe, cap 0."""
    big = dict(desired=1000.0, **FAR_AWAY)
    assert one(1000.0, 1e6, 1000.0, **big) == (FREE, 1000.0, True)
    assert one(1000.0, above(1e6), 1000.0, **big)[1] == 0.0
    assert one(1000.0, 1e6, above(1000.0), **big)[1] == 0.0
    assert one(6.0, 20.0, 6.0, **FAR_AWAY) == (FREE, 6.0, True)
    assert one(6.0, 20.0, -1e-9, **FAR_AWAY)[1] == 0.0
    assert one(6.0, 20.0, 6.0, clear=above(1e6), **FAR_AWAY)[1] == 0.0
    assert one(6.0, 20.0, 6.0, clear=-1e6, **FAR_AWAY)[0] == FREE  # a negative extent: plausible, cleared


def test_an_unknown_vehicle_state_stops_whatever_else_holds() -> None:
    """NaN speed with the pedestrian far away: as if standing at the zone's edge, cap 0, not able to
    stop (nothing is known), not committed."""
    assert one(6.0, 20.0, math.nan, **FAR_AWAY) == (EMERGENCY, 0.0, False)
    assert one(6.0, math.inf, 6.0, **FAR_AWAY) == (EMERGENCY, 0.0, False)
    assert one(6.0, 20.0, 6.0, clear=math.nan, **FAR_AWAY) == (EMERGENCY, 0.0, False)


def test_an_implausible_pedestrian_counts_as_standing_in_the_band() -> None:
    """The free case of FAR_AWAY (26 m at 6 m/s in 4.3 s, before 5000 s) turns into keeping the option
    (1 + 3 + 2 = 6 m <= 20 m) when any pedestrian input is not a measurement: a FAST speed of 1 mm/s
    (the minimum, exclusive) or NaN, a distance beyond 1e6 m, a speed beyond 1000 m/s."""
    assert one(6.0, 20.0, 6.0, **{**FAR_AWAY, "fast": 1e-3}) == (KEEP_OPTION, 6.0, True)
    assert one(6.0, 20.0, 6.0, **{**FAR_AWAY, "fast": math.nan})[0] == KEEP_OPTION
    assert one(6.0, 20.0, 6.0, **{**FAR_AWAY, "fast": above(1000.0)})[0] == KEEP_OPTION
    assert one(6.0, 20.0, 6.0, **{**FAR_AWAY, "near": above(1e6)})[0] == KEEP_OPTION
    assert one(6.0, 20.0, 6.0, **{**FAR_AWAY, "far": above(1e6)})[0] == KEEP_OPTION
    assert one(6.0, 20.0, 6.0, **{**FAR_AWAY, "walk": above(1000.0)})[0] == KEEP_OPTION
    assert one(6.0, 20.0, 6.0, **{**FAR_AWAY, "walk": -1000.0})[0] == FREE  # 1000 m/s away: plausible


def test_an_unseen_pedestrian_earns_no_walking_credit() -> None:
    """Unseen (NaN distances) while walking 1 m/s: it stands in the band as far as the envelope knows:
    10 m out at 10 m/s, (c) needs 11.6 m: the maximum brake, not the walk-out credit."""
    assert one(10.0, 10.0, 10.0, math.nan, math.nan, walk=1.0, fast=2.0) == (EMERGENCY, 5.5, True)
    assert one(10.0, 10.0, 10.0, -1.0, math.nan, walk=1.0, fast=2.0) == (EMERGENCY, 5.5, True)


def test_desired_and_command_are_made_safe() -> None:
    """desired NaN, infinite or negative: 0, so the cap is 0; desired above 1000 m/s: 1000; a command
    above desired: desired; a NaN or negative command: 0. FAR_AWAY makes every one of them free."""
    assert one(6.0, 20.0, 6.0, desired=math.nan, **FAR_AWAY)[1] == 0.0
    assert one(6.0, 20.0, 6.0, desired=math.inf, **FAR_AWAY)[1] == 0.0
    assert one(6.0, 20.0, 6.0, desired=-1.0, **FAR_AWAY)[1] == 0.0
    assert one(6.0, 20.0, 6.0, desired=0.0, **FAR_AWAY)[1] == 0.0
    assert one(2000.0, 1e5, 6.0, desired=2000.0, **FAR_AWAY)[1] == 1000.0
    assert one(8.0, 20.0, 6.0, desired=7.0, **FAR_AWAY)[1] == 7.0
    assert one(math.nan, 20.0, 6.0, **FAR_AWAY)[1] == 0.0
    assert one(-1.0, 20.0, 6.0, **FAR_AWAY)[1] == 0.0
    assert one(0.0, 20.0, 6.0, **FAR_AWAY)[1] == 0.0


def test_acceleration_credit_only_for_a_plausible_positive_acceleration() -> None:
    """Standing 1 m into the zone, 5 m to clear: with 2.5 m/s^2 toward 10 m/s it takes sqrt(2 * 5 / 2.5)
    = 2 s, before a pedestrian 2.6 m away at 1.3 m/s (2 s -- a tie, so 2.7 m: 2.08 s): it goes. With no
    credit (0, negative, NaN, beyond 1000 m/s^2) a standing car never clears first: it stays."""
    base = dict(near=2.7, far=5.0, fast=1.3, desired=10.0)
    assert one(10.0, -1.0, 0.0, accel=2.5, **base) == (FREE, 10.0, False)
    assert one(10.0, -1.0, 0.0, near=2.6, far=5.0, fast=1.3, desired=10.0, accel=2.5)[0] == BRAKE
    for accel in (0.0, -2.5, math.nan, above(1000.0)):
        assert one(10.0, -1.0, 0.0, accel=accel, **base) == (BRAKE, 0.0, False)


def test_the_turn_speed_limit_counts_for_clearing_first_and_unknown_means_none() -> None:
    """14 + 6 m at 10 m/s clears in 2 s, before a pedestrian 2.5 m away at 1 m/s. Through a turn at
    8 m/s: 2.5 s, a tie, not first; at 8.1 m/s first. A NaN or negative limit: no credit at all."""
    base = dict(near=2.5, far=4.5, fast=1.0)
    assert one(10.0, 14.0, 10.0, **base)[0] == FREE
    assert one(10.0, 14.0, 10.0, clear_speed=8.0, **base)[0] == KEEP_OPTION
    assert one(10.0, 14.0, 10.0, clear_speed=8.1, **base)[0] == FREE
    assert one(10.0, 14.0, 10.0, clear_speed=math.nan, **base)[0] == KEEP_OPTION
    assert one(10.0, 14.0, 10.0, clear_speed=-5.0, **base)[0] == KEEP_OPTION
    assert one(10.0, 14.0, 10.0, clear_speed=2000.0, **base)[0] == FREE


def test_the_reach_counts_only_when_it_is_earlier_than_the_band() -> None:
    """The same 2 s clearing; a pedestrian 3 m from the band (3 s). Its path first met 1.9 m ahead
    (1.9 s): not first. 2 m (2 s): a tie, not first. 2.1 m: first. A reach beyond the band (5 m),
    implausible (beyond 1e6 m) or NaN: the band's 3 s, first."""
    base = dict(near=3.0, far=5.0, fast=1.0)
    assert one(10.0, 14.0, 10.0, pedestrian_reach=1.9, **base)[0] == KEEP_OPTION
    assert one(10.0, 14.0, 10.0, pedestrian_reach=2.0, **base)[0] == KEEP_OPTION
    assert one(10.0, 14.0, 10.0, pedestrian_reach=2.1, **base)[0] == FREE
    for reach in (5.0, above(1e6), math.nan):
        assert one(10.0, 14.0, 10.0, pedestrian_reach=reach, **base)[0] == FREE
    # a reach behind the pedestrian (negative): it is there now, 0 s
    assert one(10.0, 14.0, 10.0, pedestrian_reach=-1.0, **base)[0] == KEEP_OPTION


def test_the_settings_are_checked_with_messages_naming_them() -> None:
    with pytest.raises(ValueError, match=r"^assumption must be one of walking, worst-case, got 'optimistic'$"):
        envelope(1.0, 1.0, 10.0, 6.0, 1.0, 5.0, 7.0, 0.0, 1.3, period=0.5, assumption="optimistic")
    for bad in (0.0, -0.5, above(1.0), math.nan):
        with pytest.raises(ValueError, match=r"^walk_on_fraction must be in \(0, 1\], got "):
            envelope(1.0, 1.0, 10.0, 6.0, 1.0, 5.0, 7.0, 0.0, 1.3, period=0.5, walk_on_fraction=bad)
    with pytest.raises(ValueError) as raised:
        envelope(1.0, 1.0, 10.0, 6.0, 1.0, 5.0, 7.0, 0.0, 1.3, period=0.5, walk_on_fraction=1.5)
    assert str(raised.value) == "walk_on_fraction must be in (0, 1], got 1.5"
    # the bound itself is allowed: a pedestrian assumed to keep all of its FAST speed
    assert one(10.0, 10.0, 10.0, -1.0, 1.999, walk=2.0, fast=2.0, walk_on_fraction=1.0)[0] == KEEP_OPTION


def test_pairs_are_decided_independently_in_one_call() -> None:
    """Three pairs broadcast against one command: each as decided on its own above."""
    decision = envelope(6.0, 20.0, [6.0, below(6.0), -6.0], 6.0, 6.0, -1.0, 1.0, 0.0, 1.3, **CAR)
    assert len(decision) == 3
    assert decision.state.tolist() == [KEEP_OPTION, BRAKE, FREE]
    assert decision.cap.tolist() == [6.0, 3.75, 6.0]
    assert decision.pedestrian_inside.tolist() == [True, True, True]


# --- the kinematic helpers, by hand -----------------------------------------------------------------

def test_stopping_distance_by_hand() -> None:
    """v**2 / (2 a) + v * lag: 36 / 18 = 2; lag 0.5 s adds 3 m; standing: 0."""
    assert stopping_distance(6.0, 9.0).tolist() == 2.0
    assert stopping_distance(6.0, 9.0, lag=0.5).tolist() == 5.0
    assert stopping_distance(np.array([0.0, 3.0]), 4.5).tolist() == [0.0, 1.0]


def test_time_to_cover_by_hand() -> None:
    """From 2 m/s at 1 m/s^2 toward 4 m/s: 4 m/s after 2 s and (2 + 4) / 2 * 2 = 6 m. 10 m: 2 s + 4 m at
    4 m/s = 3 s. 2.5 m, still accelerating: 2 t + t**2 / 2 = 2.5, t = 1. Exactly 6 m: 2 s either way."""
    assert float(time_to_cover(10.0, 2.0, 4.0, 1.0)) == pytest.approx(3.0, abs=1e-12)
    assert float(time_to_cover(2.5, 2.0, 4.0, 1.0)) == pytest.approx(1.0, abs=1e-12)
    assert float(time_to_cover(6.0, 2.0, 4.0, 1.0)) == pytest.approx(2.0, abs=1e-12)
    # already faster than the target: at the target, 10 / 4
    assert float(time_to_cover(10.0, 8.0, 4.0, 1.0)) == pytest.approx(2.5, abs=1e-12)


def test_time_to_cover_at_its_edges() -> None:
    """Nothing to cover: 0 s, even standing with no credit. Standing without credit, or a target of 0:
    never (1e9 s). A cruise so slow that it would take longer than 1e9 s: 1e9 s."""
    assert time_to_cover(0.0, 0.0, 0.0, 0.0).tolist() == 0.0
    assert time_to_cover(-3.0, 0.0, 5.0, 0.0).tolist() == 0.0
    assert time_to_cover(5.0, 0.0, 5.0, 0.0).tolist() == 1e9
    assert time_to_cover(5.0, 3.0, 0.0, 2.0).tolist() == 1e9
    assert time_to_cover(1e3, 1e-9, 1e-9, 0.0).tolist() == 1e9


# --- the pedestrian assumption as the simulations check it ----------------------------------------

def test_faster_than_fast_toward_the_band_breaks_both_assumptions() -> None:
    """The tolerance is 0.05 m/s: FAST 1.25 m/s plus 0.05 (the boundary, summed here) is not a breach;
    the next float above it is, under both assumptions."""
    fast = 1.25
    args = dict(across=-3.0, last_across=-3.5, last_walk=1.0, low=0.0, high=2.0, fast=fast)
    for assumption in ("walking", "worst-case"):
        assert not bool(breaks_assumption(walk=fast + 0.05, assumption=assumption, **args))
        assert bool(breaks_assumption(walk=above(fast + 0.05), assumption=assumption, **args))


def test_slowing_inside_the_band_breaks_only_walking() -> None:
    """Inside the band (0 <= across < 2), having walked 1.2 m/s with FAST 2: the floor is min(1.2,
    0.5 * 2) = 1 m/s, less the 0.05 tolerance: 0.95 m/s is kept, below it breaks "walking" (not the
    worst case). Walking 0.6 m/s before: its own 0.6 - 0.05 = 0.55 is the floor."""
    args = dict(last_across=0.5, low=0.0, high=2.0, fast=2.0)
    assert not bool(breaks_assumption(across=1.0, walk=0.95, last_walk=1.2, assumption="walking", **args))
    assert bool(breaks_assumption(across=1.0, walk=0.9, last_walk=1.2, assumption="walking", **args))
    assert not bool(breaks_assumption(across=1.0, walk=0.9, last_walk=1.2, assumption="worst-case", **args))
    assert not bool(breaks_assumption(across=1.0, walk=0.56, last_walk=0.6, assumption="walking", **args))
    assert bool(breaks_assumption(across=1.0, walk=0.54, last_walk=0.6, assumption="walking", **args))


def test_the_band_for_slowing_is_closed_below_and_open_above() -> None:
    """across == low (0) is inside: stopping there breaks walking; across == high (2) is past it."""
    args = dict(walk=0.0, last_across=-0.5, last_walk=1.2, low=0.0, high=2.0, fast=2.0, assumption="walking")
    assert bool(breaks_assumption(across=0.0, **args))
    assert not bool(breaks_assumption(across=2.0, **{**args, "last_across": 1.5}))
    assert not bool(breaks_assumption(across=-0.01, **args))


def test_a_standing_pedestrian_may_stay_standing_in_the_band() -> None:
    """Standing before (0.09 < 0.1 m/s) it earns no credit and may stay; from 0.1 m/s it walks on."""
    args = dict(across=1.0, walk=0.0, last_across=1.0, low=0.0, high=2.0, fast=2.0, assumption="walking")
    assert not bool(breaks_assumption(last_walk=0.09, **args))
    assert bool(breaks_assumption(last_walk=0.1, **args))


def test_coming_back_into_the_band_from_past_it_breaks_walking() -> None:
    """From across >= high (2) back to below it: a breach of "walking", not of the worst case. From
    just short of high nothing is broken."""
    args = dict(walk=-1.0, last_walk=-1.0, low=0.0, high=2.0, fast=2.0)
    assert bool(breaks_assumption(across=1.9, last_across=2.0, assumption="walking", **args))
    assert not bool(breaks_assumption(across=1.9, last_across=2.0, assumption="worst-case", **args))
    assert not bool(breaks_assumption(across=1.4, last_across=below(2.0), assumption="walking", **{**args, "last_walk": -1.0}))
    assert not bool(breaks_assumption(across=2.0, last_across=2.5, assumption="walking", **args))


def test_no_step_before_breaks_only_the_speed_rule() -> None:
    """NaN last position and speed: standing still in the band breaks nothing; too fast still does."""
    args = dict(last_across=math.nan, last_walk=math.nan, low=0.0, high=2.0, fast=2.0, assumption="walking")
    assert not bool(breaks_assumption(across=1.0, walk=0.0, **args))
    assert bool(breaks_assumption(across=1.0, walk=2.1, **args))


def test_a_standstill_is_below_the_standing_speed_both_steps() -> None:
    """0.1 m/s (the standing speed) is moving: not the person's doing, now or a step before."""
    assert not bool(walked_into_standing_vehicle(0.1, 0.0))
    assert not bool(walked_into_standing_vehicle(0.0, 0.1))
    assert bool(walked_into_standing_vehicle(below(0.1), below(0.1)))


def test_clean_multiplier_keeps_the_shape_of_what_it_cannot_read() -> None:
    """Text it cannot read, as a list of two or a tuple of three: that many stops; a bare word: one 0."""
    assert clean_multiplier(["fast", "slow"]).tolist() == [0.0, 0.0]
    assert clean_multiplier(("a", None, "b")).tolist() == [0.0, 0.0, 0.0]
    assert clean_multiplier("fast").shape == ()
    assert clean_multiplier(0.0).tolist() == 0.0


def test_slowest_per_agent_without_and_with_commitment() -> None:
    """'a' committed in one pair (9 m/s) with its other pedestrian outside the band: 9, not the other
    pair's 2. 'b' not committed anywhere: its slowest, 1, even though 'a' is committed. A committed
    pair that sets no speed (NaN) does not make its agent committed."""
    agents = np.array(["a", "a", "b", "b", "c", "c"], dtype=object)
    speeds = np.array([9.0, 2.0, 4.0, 1.0, math.nan, 3.0])
    committed = np.array([True, False, False, False, True, False])
    outside = np.zeros(6, dtype=bool)
    assert slowest_per_agent(agents, speeds, committed, outside) == {"a": 9.0, "b": 1.0, "c": 3.0}
    # without the commitment arrays (or with only one of them): the slowest of every pair
    assert slowest_per_agent(agents, speeds, committed) == {"a": 2.0, "b": 1.0, "c": 3.0}
    assert slowest_per_agent(agents, speeds, None, outside) == {"a": 2.0, "b": 1.0, "c": 3.0}


# --- more boundaries, found by mutation testing ----------------------------------------------------

def test_the_documented_default_car() -> None:
    """Defaults: comfortable 4.5, maximum 9 m/s^2, 1 m margin, reaction = period, no acceleration
    credit. So the keep-option bound at 6 m/s is 6 m and comfortable braking reaches 4 m (as above),
    and a car standing 1 m into the zone never clears first (with 1 m/s^2 it would: 5 m in sqrt(10)
    = 3.16 s, before a pedestrian 5 m away at 1.3 m/s, 3.85 s)."""
    def default(command: float, d: float, v: float, near: float, far: float) -> tuple[str, float]:
        decision = envelope(command, 20.0, d, 6.0, v, near, far, 0.0, 1.3, period=0.5)
        return decision.state[0], float(decision.cap[0])

    assert default(6.0, 6.0, 6.0, -1.0, 1.0) == (KEEP_OPTION, 6.0)
    assert default(6.0, below(6.0), 6.0, -1.0, 1.0) == (BRAKE, 3.75)
    assert default(6.0, below(4.0), 6.0, -1.0, 1.0) == (EMERGENCY, 1.5)
    assert default(10.0, -1.0, 0.0, 5.0, 7.0) == (BRAKE, 0.0)
    assert one(10.0, -1.0, 0.0, 5.0, 7.0, desired=10.0, accel=1.0) == (FREE, 10.0, False)


def test_a_slow_desired_speed_or_command_is_kept() -> None:
    """0.5 m/s is a speed like any other: the cap of a free pair is the command 0.5 (desired 0.5, or a
    command of 0.5 below desired 20)."""
    assert one(0.5, 20.0, 0.5, desired=0.5, **FAR_AWAY) == (FREE, 0.5, True)
    assert one(0.5, 20.0, 0.5, **FAR_AWAY) == (FREE, 0.5, True)


def test_an_unknown_speed_stops_even_over_a_short_period() -> None:
    """Unknown speed, period 0.1 s: the cap is 0, not (some assumed speed) - 9 * 0.1."""
    assert one(6.0, 20.0, math.nan, period=0.1, **FAR_AWAY) == (EMERGENCY, 0.0, False)


def test_no_clearing_credit_from_an_unknown_or_negative_turn_speed() -> None:
    """With the pedestrian 5000 s away any positive clearing speed would be first; a NaN, negative or
    zero limit gives none: 20 m out at 6 m/s the option is kept instead (6 m needed)."""
    for limit in (math.nan, -5.0, 0.0):
        assert one(6.0, 20.0, 6.0, clear_speed=limit, **FAR_AWAY) == (KEEP_OPTION, 6.0, True)


def test_acceleration_credit_from_one_metre_per_second_squared() -> None:
    """1 m/s^2: 5 m from a standstill in sqrt(2 * 5 / 1) = 3.16 s, before a pedestrian 4.2 m away at
    1.3 m/s (3.23 s): it goes."""
    assert one(10.0, -1.0, 0.0, 4.2, 6.5, desired=10.0, accel=1.0) == (FREE, 10.0, False)


def test_an_unseen_pedestrian_is_inside_the_band() -> None:
    """NaN pedestrian: inside the band, entering now. A car 2 m out at 10 m/s would clear 8 m in 0.8 s
    and cannot stop (5.6 m): with a person in the band it brakes at the maximum (not committed, not
    clear first), 10 - 4.5; and the decision reports the pedestrian inside."""
    decision = envelope(10.0, 20.0, 2.0, 6.0, 10.0, math.nan, math.nan, 0.0, 1.3, **CAR)
    assert (decision.state[0], float(decision.cap[0]), bool(decision.pedestrian_inside[0])) == (EMERGENCY, 5.5, True)


def test_an_unseen_pedestrian_earns_no_credit_for_walking_out() -> None:
    """NaN pedestrian, car 30 m out at 10 m/s (3 s away) braking at most 2 m/s^2 (25 m) and
    comfortably 1.5 (33 m): (c) needs 1 + 5 + 25 = 31 m > 30; it can stop, so the maximum brake,
    10 - 2 * 0.5 = 9, with no credit for a pedestrian walking out of the band."""
    assert one(10.0, 30.0, 10.0, math.nan, math.nan, comfort_decel_mps2=1.5, max_decel_mps2=2.0) == (EMERGENCY, 9.0, True)


def test_a_pedestrian_close_to_the_band_may_enter_within_a_second() -> None:
    """0.5 m from the band at 1 m/s: it may enter after 0.5 s, before a car 2 m out at 10 m/s clears
    8 m (0.8 s); that car cannot stop (5.6 m needed) and the pedestrian is outside: committed. Both
    assumptions."""
    for assumption in ("walking", "worst-case"):
        assert one(10.0, 2.0, 10.0, 0.5, 2.5, fast=1.0, assumption=assumption) == (COMMITTED, 10.0, False)


def test_worst_case_a_pedestrian_in_the_band_enters_now() -> None:
    """Worst case, inside: enter after 0 s, so the 0.8 s clearing is not first; the maximum brake."""
    assert one(10.0, 2.0, 10.0, -1.0, 1.0, assumption="worst-case") == (EMERGENCY, 5.5, False)


def test_worst_case_a_pedestrian_at_the_far_edge_is_past_not_inside() -> None:
    """far 0: past the band, not in it. Worst case it may come back, but a car that cannot stop (1 m out
    at 6 m/s) clears rather than brakes onto the crossing: committed, as for any pedestrian outside."""
    assert one(6.0, 1.0, 6.0, -2.0, 0.0, assumption="worst-case") == (COMMITTED, 6.0, False)


def test_arrival_counts_the_acceleration_to_the_command() -> None:
    """10 m/s commanded 14, accelerating at most 2 m/s^2: within one reaction time it may be at 11 m/s
    and then gain 2 m/s^2 toward 14: 12 m in t with 11 t + t**2 = 12, t = 1 s. A pedestrian leaving the
    band after 1.05 s is not out first at the command; holding 10 m/s it arrives after 1.2 s, so the
    present speed is kept (where (c) holds too: 1 + 5 + 100 / 18 = 11.6 m <= 12 m). Cruising at 11 m/s
    the command would wrongly arrive after 1.09 s."""
    assert one(14.0, 12.0, 10.0, -1.0, 1.05, walk=1.0, fast=2.0, max_accel_mps2=2.0) == (KEEP_OPTION, 10.0, True)


def test_time_to_cover_below_one_metre_per_second() -> None:
    """1 m at a steady 0.5 m/s: 2 s (a slow speed is a speed). From 3 m/s at 2 m/s^2 toward 10 m/s,
    4 m: 3 t + t**2 = 4, t = 1 s."""
    assert float(time_to_cover(1.0, 0.5, 0.5, 0.0)) == pytest.approx(2.0, abs=1e-12)
    assert float(time_to_cover(4.0, 3.0, 10.0, 2.0)) == pytest.approx(1.0, abs=1e-12)


def test_slowest_per_agent_takes_the_slowest_wherever_it_comes() -> None:
    """The slowest first, then faster ones: still the slowest. No pairs at all: no speeds."""
    assert slowest_per_agent(np.array(["a", "a", "a"]), np.array([1.0, 4.0, 2.0])) == {"a": 1.0}
    empty = np.array([], dtype=bool)
    assert slowest_per_agent(np.array([], dtype=object), np.array([]), empty, empty) == {}
