"""The safety envelope: worked cases of each state, its bounds on any input, and the invariant (no
contact while the pedestrian respects the assumption) in a 1-D kinematic simulation."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from chicken_traffic.safety import (BRAKE, COMMITTED, EMERGENCY, FREE, KEEP_OPTION, clean_multiplier, envelope,
                                    slowest_per_agent, stopping_distance, time_to_cover, walked_into_standing_vehicle)

CAR = dict(period=0.5, comfort_decel_mps2=4.5, max_decel_mps2=9.0, stop_margin_m=1.0)
FAST_CAR = 13.89


def one(command, d, v, near, far, walk=1.3, desired=FAST_CAR, clear=6.0, fast=1.3, **changes):
    decision = envelope(command, desired, d, clear, v, near, far, walk, fast, **{**CAR, **changes})
    return decision.state[0], float(decision.cap[0]), bool(decision.can_stop[0])


def test_kinematics_by_hand():
    assert float(stopping_distance(13.89, 9.0)) == pytest.approx(13.89**2 / 18)  # 10.72 m
    assert float(stopping_distance(10.0, 5.0, lag=0.5)) == pytest.approx(5.0 + 10.0)
    # 10 m at a steady 5 m/s: 2 s; from 0 at 2 m/s^2 up to 4 m/s: 2 s and 4 m, then 6 m at 4 m/s
    assert time_to_cover(10.0, 5.0, 5.0, 0.0) == pytest.approx(2.0)
    assert time_to_cover(10.0, 0.0, 4.0, 2.0) == pytest.approx(2.0 + 6.0 / 4.0)
    assert time_to_cover(0.25, 0.0, 4.0, 2.0) == pytest.approx(0.5)  # still accelerating: t = sqrt(2 d / a)
    assert time_to_cover(10.0, 0.0, 4.0, 0.0) >= 1e9  # standing, no acceleration credit: never
    assert time_to_cover(10.0, 8.0, 4.0, 2.0) == pytest.approx(2.5)  # a lower command: at the command


def test_clearing_before_the_pedestrian_can_enter_is_free():
    # clears 15 + 6 m at 13.89 m/s in 1.51 s; the pedestrian needs 3 m / 1.3 m/s = 2.31 s to enter
    assert one(FAST_CAR, 15.0, FAST_CAR, 3.0, 5.3) == (FREE, FAST_CAR, True)
    # 1 m from the band it enters in 0.77 s, before the car clears at 0.79 s; it cannot stop (5 m < 10.7 m)
    # and the pedestrian is not in the band yet: committed, it keeps its speed even on a SLOW draw
    assert one(FAST_CAR / 2, 5.0, FAST_CAR, 1.0, 3.3) == (COMMITTED, FAST_CAR, False)


def test_a_vehicle_standing_in_the_zone_sets_off_only_if_it_clears_first():
    # front 2 m into the zone, 4 m left to clear; from a standstill at 2.6 m/s^2 toward 6.51 m/s it
    # covers 4 m in sqrt(2 * 4 / 2.6) = 1.754 s (still accelerating: 6.51 m/s is reached after 8.15 m)
    standing = dict(command=6.51, d=-2.0, v=0.0, desired=6.51, clear=6.0, accel=2.6)
    # a person 3 m from the band enters after 3 / 1.3 = 2.308 s: the car clears first and goes
    assert one(**standing, near=3.0, far=5.3) == (FREE, 6.51, False)
    # 2 m from it, after 1.538 s: before the car is out, so it stays where it stands
    assert one(**standing, near=2.0, far=4.3) == (BRAKE, 0.0, False)
    # without acceleration credit (a queue ahead) a standing car never clears first: it stands
    assert one(**{**standing, "accel": 0.0}, near=3.0, far=5.3) == (BRAKE, 0.0, False)
    # rolling at 1 m/s behind that queue it needs 4 s to clear and cannot stop before the zone
    # either, but it is not standing: committed, it goes on rather than stop on the crossing
    assert one(**{**standing, "accel": 0.0, "v": 1.0}, near=3.0, far=5.3) == (COMMITTED, 6.51, False)


def test_a_pedestrian_first_only_counts_if_it_is_out_before_the_next_step_s_speed_could_arrive():
    # found by the 1-D invariant: 3.35 m out at 11.3 m/s, a person 0.286 m short of leaving the band at
    # 1 m/s (0.286 s). Accelerating smoothly at 2.6 m/s^2 the car would arrive after 0.291 s; but SUMO
    # applies the next step's speed at once, min(12, 11.3 + 2.6 * 0.5) = 12 m/s, and 3.35 / 12 = 0.279 s
    # is before the person is out. At its present 11.3 m/s it arrives after 0.296 s, when the person is
    # out: it keeps that speed, not the command
    assert one(12.0, 3.35, 11.3, 2.114 - 2.4, 2.4 - 2.114, walk=1.0, desired=12.0, fast=2.0, comfort_decel_mps2=2.0,
               max_decel_mps2=4.0, max_accel_mps2=2.6) == (KEEP_OPTION, 11.3, False)


def test_the_option_to_stop_is_kept_to_the_last_period():
    # (c) holds while d - 1 - 13.89 * 0.5 >= 13.89^2 / 18, i.e. d >= 18.663 m; the pedestrian
    # 0.5 m from the band enters long before the car clears
    assert one(FAST_CAR, 18.67, FAST_CAR, 0.5, 2.8) == (KEEP_OPTION, FAST_CAR, True)
    # just short of it: comfortable braking needs 21.4 m + 1 m, so at its maximum: 13.89 - 9 * 0.5
    assert one(FAST_CAR, 18.65, FAST_CAR, 0.5, 2.8) == (EMERGENCY, pytest.approx(FAST_CAR - 4.5), True)


def test_comfortable_braking_where_it_still_suffices():
    # 5 m/s, 4.5 m out: (c) needs 1 + 2.5 + 25/18 = 4.89 m; comfortable braking stops in 25/9 = 2.78 m
    assert one(5.0, 4.5, 5.0, 0.5, 2.8) == (BRAKE, pytest.approx(5.0 - 4.5 * 0.5), True)
    assert one(5.0, 4.9, 5.0, 0.5, 2.8)[0] == KEEP_OPTION
    assert one(5.0, 2.8, 5.0, 0.5, 2.8)[0] == BRAKE  # into the 1 m margin, but before the zone
    assert one(5.0, 2.7, 5.0, 0.5, 2.8) == (EMERGENCY, pytest.approx(5.0 - 9.0 * 0.5), True)  # 25/18 = 1.39 m at 9 m/s^2
    # standing at the line for a person standing in the band: holding (a brake), no emergency
    assert one(FAST_CAR, 0.3, 0.0, -1.0, 1.0, walk=0.0) == (BRAKE, 0.0, True)


def test_a_faster_draw_does_not_undo_the_option_kept_at_the_present_speed():
    # at 5 m/s, 18 m out, a FAST command (13.89) would not keep the option; holding 5 m/s does
    assert one(FAST_CAR, 18.0, 5.0, 0.5, 2.8) == (KEEP_OPTION, 5.0, True)


def test_a_pedestrian_walking_out_of_the_band_before_the_car_arrives():
    # inside the band, 0.5 m from leaving at no less than half of 1.3 m/s: gone in 0.77 s; the car
    # arrives in 15 / 13.89 = 1.08 s
    assert one(FAST_CAR, 15.0, FAST_CAR, -1.0, 0.5) == (KEEP_OPTION, FAST_CAR, True)
    # the RSS-like worst case gives no such credit (it may stop in the band): (c) fails at 15 m
    assert one(FAST_CAR, 15.0, FAST_CAR, -1.0, 0.5, assumption="worst-case") == (EMERGENCY, pytest.approx(9.39), True)
    # a standing pedestrian in the band earns none either
    assert one(FAST_CAR, 15.0, FAST_CAR, -1.0, 0.5, walk=0.0)[0] == EMERGENCY
    # inside the band and too late to stop: the maximum braking, not clearing through the person
    assert one(FAST_CAR, 5.0, FAST_CAR, -1.0, 2.0, walk=0.0) == (EMERGENCY, pytest.approx(9.39), False)


def test_a_pedestrian_past_the_band():
    assert one(FAST_CAR, 3.0, FAST_CAR, -3.0, -0.2)[0] == FREE
    # the worst case lets it turn back: 0.2 m away at 1.3 m/s, it is back before the car clears
    assert one(FAST_CAR, 3.0, FAST_CAR, -3.0, -0.2, assumption="worst-case")[0] == COMMITTED


def test_missing_inputs_fail_safe():
    # an unseen pedestrian counts as one standing in the band: a car 15 m out brakes
    assert one(FAST_CAR, 15.0, FAST_CAR, math.nan, math.nan)[0] == EMERGENCY
    # an unknown vehicle state stops
    assert one(FAST_CAR, math.nan, FAST_CAR, 30.0, 32.0)[1] == 0.0
    assert one(FAST_CAR, 50.0, math.nan, 30.0, 32.0)[1] == 0.0
    with pytest.raises(ValueError, match="assumption must be one of walking, worst-case"):
        one(FAST_CAR, 50.0, 1.0, 30.0, 32.0, assumption="optimistic")


anything = st.floats(allow_nan=True, allow_infinity=True)


@given(st.lists(anything, min_size=9, max_size=9), st.sampled_from(["walking", "worst-case"]))
def test_the_cap_is_never_faster_than_what_it_modulates(values, assumption):
    command, desired, *rest = values
    decision = envelope(command, desired, *rest, period=0.5, assumption=assumption)
    cap, state = float(decision.cap[0]), decision.state[0]
    limit = desired if math.isfinite(desired) and desired >= 0 else 0.0
    assert math.isfinite(cap) and 0.0 <= cap <= limit
    if state != COMMITTED and math.isfinite(command) and command >= 0:
        assert cap <= command


# --- the invariant in a 1-D kinematic simulation --------------------------------------------------
PERIOD, LENGTH, ZONE, BAND, ACCEL = 0.5, 4.5, 0.6, 2.4, 2.6


def inside_during(start: float, speed: float, low: float, high: float) -> tuple[float, float]:
    """The part of [0, PERIOD] during which ``start + speed t`` lies in (low, high); empty: (1, 0)."""
    if abs(speed) < 1e-12:
        return (0.0, PERIOD) if low < start < high else (1.0, 0.0)
    a, b = sorted(((low - start) / speed, (high - start) / speed))
    return max(a, 0.0), min(b, PERIOD)


@settings(max_examples=150)
@given(data=st.data(), assumption=st.sampled_from(["walking", "worst-case"]), credit=st.booleans(), bound=st.booleans(),
       desired=st.floats(1.0, 20.0), fast=st.floats(0.5, 2.5), decel=st.floats(2.0, 6.0), extra=st.floats(1.0, 2.0),
       near=st.floats(0.2, 25.0), slack=st.floats(0.0, 60.0))
def test_no_contact_while_the_pedestrian_respects_the_assumption(data, assumption, credit, bound, desired, fast, decel,
                                                                  extra, near, slack):
    """A car following the envelope (SUMO's timing: a command is the next step's speed, acceleration
    limited, braking as commanded) and a pedestrian moving as the assumption allows, chosen by
    hypothesis step by step, with the game drawing FAST or SLOW at random: never both in their zones."""
    max_decel = decel * extra
    options = dict(period=PERIOD, comfort_decel_mps2=decel, max_decel_mps2=max_decel, stop_margin_m=1.0,
                   assumption=assumption, accel=ACCEL if credit else 0.0, max_accel_mps2=ACCEL if bound else math.inf)
    # start where the option to stop is kept: (c) at the desired speed, plus some slack
    d = 1.0 + desired * PERIOD + desired**2 / (2 * max_decel) + slack
    v, y, walk = desired, -near, 0.0  # the band is (0, BAND) on the pedestrian's path
    for _ in range(80):
        command = desired * data.draw(st.sampled_from([1.0, 0.5]))
        cap = float(envelope(command, desired, d, ZONE + LENGTH, v, -y, BAND - y, walk, fast, **options).cap[0])
        new_v = min(cap, v + ACCEL * PERIOD)
        # the pedestrian's next speed, as the assumption allows
        in_band, past = 0.0 < y < BAND, y >= BAND
        if assumption == "worst-case":
            new_walk = data.draw(st.floats(-fast, fast))
        elif past:
            new_walk = data.draw(st.floats(0.0, fast))  # does not come back
        elif in_band and walk >= 0.1:  # walks on at no less than min(its speed, half its FAST speed)
            new_walk = data.draw(st.floats(min(walk, fast / 2), fast))
        else:
            new_walk = data.draw(st.floats(-fast, fast))
        car = inside_during(-d, new_v, 0.0, ZONE + LENGTH)  # the front from the zone's near edge to the back past it
        person = inside_during(y, new_walk, 0.0, BAND)
        assert max(car[0], person[0]) >= min(car[1], person[1]), (d, v, y, walk, new_v, new_walk)
        d, v, y, walk = d - new_v * PERIOD, new_v, y + new_walk * PERIOD, new_walk


@pytest.mark.parametrize("value, expected", [(0.5, 0.5), (1.0, 1.0), (2.0, 1.0), (-0.3, 0.0), (math.nan, 0.0),
                                             (math.inf, 1.0), (None, 0.0), ("fast", 0.0), ("0.5", 0.5)])
def test_one_rule_for_a_bad_multiplier_everywhere(value, expected):
    assert float(clean_multiplier(value)) == expected
    assert clean_multiplier([0.5, math.nan, 3.0]).tolist() == [0.5, 0.0, 1.0]


def test_each_agent_takes_its_slowest_command_unless_committed_to_clearing():
    agents = np.array(["a", "a", "b", "c", "c"], dtype=object)
    speeds = np.array([5.0, 3.0, math.nan, 9.0, 2.0])  # "b" has no command; "c" is committed in its first pair
    assert slowest_per_agent(agents, speeds) == {"a": 3.0, "c": 2.0}
    committed = np.array([False, False, False, True, False])
    # c's other pedestrian is outside the band: c clears the crossing it cannot stop before
    assert slowest_per_agent(agents, speeds, committed, np.zeros(5, dtype=bool)) == {"a": 3.0, "c": 9.0}
    # inside the band it still binds
    assert slowest_per_agent(agents, speeds, committed, np.array([False] * 4 + [True])) == {"a": 3.0, "c": 2.0}


def test_clearing_first_counts_the_turns_speed_limit():
    # 15 m + 6 m at 13.89 m/s clears in 1.51 s, before the person enters at 2.31 s; through a turn
    # taken at 6.5 m/s it takes 3.2 s: not first, and 15 m out (c) holds at neither speed
    assert one(FAST_CAR, 15.0, FAST_CAR, 3.0, 5.3)[0] == FREE
    assert one(FAST_CAR, 15.0, FAST_CAR, 3.0, 5.3, clear_speed=6.5)[0] == EMERGENCY


@pytest.mark.parametrize("speed, last_speed, walked_in", [
    (0.0, 0.0, True),  # stood still before and at the contact: the person walked into it
    (0.09, 0.05, True),  # creeping below the standing speed (0.1 m/s) counts as standing
    (0.0, 2.0, False),  # it was moving a step before: it arrived onto the person
    (0.5, 0.0, False),  # moving at the contact
    (0.0, float("nan"), False),  # no step before: nothing shows it stood
])
def test_a_contact_with_a_car_at_a_standstill_is_the_persons(speed, last_speed, walked_in):
    assert bool(walked_into_standing_vehicle(speed, last_speed)) is walked_in


@pytest.mark.parametrize("reach, state", [(None, FREE), (2.6, KEEP_OPTION), (9.0, FREE), (float("nan"), FREE)])
def test_a_body_that_reaches_the_person_before_the_band_is_no_clearing_first(reach, state):
    # 20 m before a zone it clears in (20 + 10) / 10 = 3 s; the person is 5.2 m from the band at 1.3 m/s
    # (4 s): the car clears first. If its body reaches the person's path 2.6 m ahead of it (2 s, a corner
    # a turning car cuts) it may not count on that and keeps the option to stop (19 m ahead against
    # 5 + 5.6 m). A reach beyond the band, or none (NaN), changes nothing: the band is the latest.
    decided = envelope(10.0, 10.0, 20.0, 10.0, 10.0, 5.2, 8.6, 1.3, 1.3, pedestrian_reach=reach, **CAR)
    assert decided.state.tolist() == [state]


# --- right of way: a pedestrian who yields ---------------------------------------------------------
def test_a_yielding_pedestrian_does_not_slow_the_vehicle_but_one_in_the_band_or_unseen_does():
    # 10 m from the zone at 13.89 m/s with a person 0.3 m from the band: without right of way an emergency
    # (13.89**2 / 18 = 10.7 m > 10 m is past stopping, so committed; at 12 m/s it can stop: 8 m < 10 m)
    assert one(FAST_CAR, 10.0, 12.0, 0.3, 2.7)[0] == EMERGENCY
    assert one(FAST_CAR, 10.0, 12.0, 0.3, 2.7, pedestrian_yields=True)[:2] == (FREE, FAST_CAR)
    assert one(6.0, 10.0, 12.0, 0.3, 2.7, pedestrian_yields=True)[:2] == (FREE, 6.0)  # the command is kept, not raised
    # inside the band (near <= 0 < far) or unseen, yielding counts for nothing
    assert one(FAST_CAR, 10.0, 12.0, -0.5, 1.9, pedestrian_yields=True)[0] == EMERGENCY
    assert one(FAST_CAR, 10.0, 12.0, math.nan, 2.7, pedestrian_yields=True)[0] == EMERGENCY


@given(data=st.data(), assumption=st.sampled_from(["walking", "worst-case"]), desired=st.floats(1.0, 20.0),
       fast=st.floats(0.5, 2.5), decel=st.floats(2.0, 6.0), extra=st.floats(1.0, 2.0), start=st.floats(0.0, 80.0),
       switch=st.integers(0, 60))
def test_no_contact_with_a_person_who_takes_the_right_of_way_while_the_vehicle_can_stop(data, assumption, desired, fast, decel,
                                                                                         extra, start, switch):
    """The vehicle has the right of way: the person waits off the band (yields) until step ``switch``,
    then walks as the assumption allows. Whenever the envelope said at that step that the vehicle could
    still stop, the two are never in their zones at once (before it, the yielding person never slowed
    the car: it drove its command)."""
    max_decel = decel * extra
    options = dict(period=PERIOD, comfort_decel_mps2=decel, max_decel_mps2=max_decel, stop_margin_m=1.0,
                   assumption=assumption, max_accel_mps2=ACCEL)
    d, v, y, walk = start, desired, -data.draw(st.floats(0.05, 3.0)), 0.0
    could_stop = None
    for step in range(80):
        command = desired * data.draw(st.sampled_from([1.0, 0.5]))
        yields = step < switch
        decision = envelope(command, desired, d, ZONE + LENGTH, v, -y, BAND - y, walk, fast, pedestrian_yields=yields, **options)
        cap = float(decision.cap[0])
        if yields:
            assert cap == command or d + ZONE + LENGTH <= 0  # a yielding person never slows it
        elif could_stop is None:
            could_stop = bool(decision.can_stop[0])
        new_v = min(cap, v + ACCEL * PERIOD)
        if yields:  # waits off the band, at the kerb or walking up to it
            new_walk = data.draw(st.floats(0.0, min(fast, 0.9 * -y / PERIOD)))  # never reaching the band
        elif assumption == "worst-case":
            new_walk = data.draw(st.floats(-fast, fast))
        elif y >= BAND:
            new_walk = data.draw(st.floats(0.0, fast))
        elif 0.0 < y < BAND and walk >= 0.1:
            new_walk = data.draw(st.floats(min(walk, fast / 2), fast))
        else:
            new_walk = data.draw(st.floats(-fast, fast))
        car = inside_during(-d, new_v, 0.0, ZONE + LENGTH)
        person = inside_during(y, new_walk, 0.0, BAND)
        if could_stop:
            assert max(car[0], person[0]) >= min(car[1], person[1]), (step, d, v, y, walk, new_v, new_walk)
        d, v, y, walk = d - new_v * PERIOD, new_v, y + new_walk * PERIOD, new_walk
