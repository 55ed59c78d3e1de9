"""vehicle_io.modulation: the one place nav2's command is changed, pinned value by value (issue 15).

The module docstring's invariants: the multiplier is cleaned by the core's rule (clipped to [0, 1], not a number: 0),
the whole linear vector is scaled (x, y and z alike) and held to ``speed_cap`` by its norm, angular is nav2's unless
the result is a stop (then the zero Twist), and a reversing command (``linear.x < 0``) passes unchanged. The
commands use powers of two (and 3-4-5 triangles) so every expected value is exact and worked by hand in a comment.

Also ModulatorCore (in-process, no DDS): ``plan_timeout`` and a non-default ``slow_multiplier`` reaching cmd_vel.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

pytest.importorskip("cyclonedds")

from test_ros_safety import COMMAND, SECOND, T0, make_core, nobody, plan, pose, walking_pedestrian  # noqa: E402

from vehicle_io import messages as m  # noqa: E402
from vehicle_io.config import default_config  # noqa: E402
from vehicle_io.modulation import forward_speed, is_finite_twist, modulate  # noqa: E402

ANGULAR = m.Vector3(0.125, -0.25, 0.5)
FORWARD = m.Twist(m.Vector3(0.5, 0.25, -0.125), ANGULAR)
"""nav2 driving forward with a sideways and a vertical component, turning about all three axes."""


def twist(x: float, y: float = 0.0, z: float = 0.0, angular: m.Vector3 = ANGULAR) -> m.Twist:
    return m.Twist(m.Vector3(x, y, z), angular)


# -- the multiplier ------------------------------------------------------------------------------------------

def test_the_whole_linear_vector_is_scaled_and_angular_kept():
    """x, y and z are all multiplied (0.25 x (0.5, 0.25, -0.125) = (0.125, 0.0625, -0.03125), exact in binary);
    angular is nav2's: a slowed pod still steers as nav2 asks."""
    assert modulate(FORWARD, 0.25) == twist(0.125, 0.0625, -0.03125)


@pytest.mark.parametrize("multiplier", [1.0, 1.5, 2.0, 1e300, math.inf, 2])
def test_a_multiplier_of_one_or_more_is_nav2s_command(multiplier):
    """Above 1 is clipped to 1 (an int too): never faster than nav2, the command comes out as it went in."""
    assert modulate(FORWARD, multiplier) == FORWARD


@pytest.mark.parametrize("multiplier", [0.0, -0.0, -1e-300, -0.5, -1.0, -2.0, -math.inf, math.nan, 0, None, "fast"])
def test_a_multiplier_of_zero_or_less_or_not_a_number_is_a_stop(multiplier):
    """Zero, negative (clipped to 0) and anything that is not a number (NaN, None, text that does not read as one, a
    list) stop the pod: the zero Twist, angular included, as nav2's collision monitor stops (no turn on the spot)."""
    assert modulate(FORWARD, multiplier) == m.Twist()


@pytest.mark.parametrize("multiplier, scaled", [(0.5, 0.25), (2.0 ** -1000, 2.0 ** -1001), (0.75, 0.375), ("0.5", 0.25)])
def test_a_multiplier_inside_zero_one_scales(multiplier, scaled):
    """(0, 1) scales linear.x = 0.5 by it (0.5 x 0.5 = 0.25, 0.5 x 0.75 = 0.375); the tiniest positive is a crawl,
    not a stop (angular kept); text that reads as a number is that number (the core's rule)."""
    published = modulate(twist(0.5, angular=ANGULAR), multiplier)
    assert published.linear.x == scaled and published.angular == ANGULAR


def test_a_numpy_multiplier_is_a_multiplier():
    """The controller's multipliers may be numpy scalars (float64 is a float): 0.5 halves linear.x = 0.5."""
    np = pytest.importorskip("numpy")
    assert modulate(FORWARD, np.float64(0.5)).linear == m.Vector3(0.25, 0.125, -0.0625)
    assert modulate(FORWARD, np.float32(2.0)) == FORWARD and modulate(FORWARD, np.float64("nan")) == m.Twist()


# -- reversing -----------------------------------------------------------------------------------------------

@pytest.mark.parametrize("multiplier, cap", [(0.5, math.inf), (0.0, math.inf), (math.nan, math.inf), (1.0, 0.1), (0.5, 0.0), (0.5, math.nan)])
def test_a_reversing_command_passes_unchanged(multiplier, cap):
    """linear.x < 0: nav2's command as it is, whatever the multiplier or the cap (the game and the envelope are about
    driving forward into a conflict; the core itself stops a reversing pod while an input is missing)."""
    reverse = twist(-0.5, 0.25, 0.125)
    assert modulate(reverse, multiplier, cap) == reverse


def test_zero_forward_speed_is_not_reversing():
    """linear.x == 0 (and -0.0) is not reversing: a sideways command is scaled like any other (0.5 x 0.5 = 0.25),
    and held to the cap by its norm (|(0, 0.3, 0.4)| = 0.5 > 0.25: halved)."""
    assert modulate(twist(0.0, 0.5), 0.5) == twist(0.0, 0.25)
    assert modulate(twist(-0.0, 0.5), 0.5).linear.y == 0.25
    assert modulate(twist(0.0, 0.3, 0.4), 1.0, 0.25) == twist(0.0, 0.15, 0.2)
    assert modulate(twist(-1e-9, 0.5), 0.5) == twist(-1e-9, 0.5), "the slightest reverse passes unchanged"


# -- the cap -------------------------------------------------------------------------------------------------

def test_the_cap_holds_the_norm_of_linear():
    """|(0.3, 0.4, 0)| = 0.5 m/s under a cap of 0.25: every component halved (0.15, 0.2), angular kept; the cap binds
    the norm, not linear.x alone (0.3 alone would be cut to 0.25)."""
    assert modulate(twist(0.3, 0.4), 1.0, 0.25) == twist(0.15, 0.2)
    assert modulate(twist(0.3, 0.0, 0.4), 1.0, 0.25) == twist(0.15, 0.0, 0.2), "z counts in the norm too"


def test_the_cap_and_the_multiplier_take_the_slower():
    """Speed 0.5: x 0.25 is 0.125, under a cap of 0.2 (the multiplier binds); x 0.75 is 0.375, over it: 0.2 / 0.5 = 0.4
    of nav2's (linear.x 0.5 -> 0.2)."""
    command = twist(0.5)
    assert modulate(command, 0.25, 0.2) == twist(0.125)
    assert modulate(command, 0.75, 0.2).linear.x == pytest.approx(0.2, rel=1e-15)


@pytest.mark.parametrize("cap", [0.5, 1.0, 2.0, math.inf])
def test_a_cap_at_or_above_the_speed_changes_nothing(cap):
    """Speed 0.5 under a cap of 0.5 (the boundary), 1, 2 or none: nav2's command (the cap binds only above it)."""
    assert modulate(twist(0.3, 0.4), 1.0, cap) == twist(0.3, 0.4)


@pytest.mark.parametrize("cap", [0.0, -0.0, -0.1, -math.inf, math.nan])
def test_a_cap_of_zero_negative_or_not_a_number_is_a_stop(cap):
    """A cap of 0 stops; a negative one or NaN (a broken envelope) too: the zero Twist, angular included."""
    assert modulate(FORWARD, 1.0, cap) == m.Twist()
    assert modulate(FORWARD, 0.5, cap) == m.Twist()


def test_a_stop_zeroes_angular_even_for_a_turn_on_the_spot():
    """nav2 turning on the spot (linear zero): a stop (multiplier 0 or cap 0) publishes no turn either; any other
    multiplier or cap leaves the turn as nav2's (its forward speed 0 is under every cap)."""
    spin = twist(0.0)
    assert modulate(spin, 0.0) == m.Twist() and modulate(spin, 1.0, 0.0) == m.Twist() and modulate(spin, math.nan) == m.Twist()
    assert modulate(spin, 0.5) == spin and modulate(spin, 1.0, 0.1) == spin and modulate(spin, 1.0, 1.0) == spin


# -- forward_speed and is_finite_twist -----------------------------------------------------------------------

@pytest.mark.parametrize("linear, speed", [
    ((0.3, 0.4, 0.0), 0.5), ((0.3, 0.0, 0.4), 0.5), ((0.0, 0.3, 0.4), 0.5), ((0.0, 0.0, 0.0), 0.0), ((0.25, 0.0, 0.0), 0.25),
    ((-0.3, 0.4, 0.0), 0.0), ((-1e-9, 5.0, 5.0), 0.0),
])
def test_forward_speed_is_the_norm_of_linear_and_zero_reversing(linear, speed):
    """3-4-5 in every pair of axes: 0.5; linear.x == 0 is forward (its norm), any linear.x < 0 is reversing: 0."""
    assert forward_speed(m.Twist(m.Vector3(*linear), ANGULAR)) == speed


@pytest.mark.parametrize("component", ["linear.x", "linear.y", "linear.z", "angular.x", "angular.y", "angular.z"])
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_is_finite_twist_checks_every_component(component, bad):
    """One non-finite component anywhere, linear or angular, makes the command not finite (the core drops it)."""
    values = {"linear": [0.5, 0.25, 0.125], "angular": [0.5, 0.25, 0.125]}
    vector, axis = component.split(".")
    values[vector]["xyz".index(axis)] = bad
    command = m.Twist(m.Vector3(*values["linear"]), m.Vector3(*values["angular"]))
    assert not is_finite_twist(command)
    assert is_finite_twist(FORWARD) and is_finite_twist(m.Twist()) and is_finite_twist(twist(-1e300, 1e300))


# -- a general claim -----------------------------------------------------------------------------------------

# magnitudes 0 or from 1e-3: squares of tinier ones lose digits as subnormals, which would blur the norm computed below
forward = st.one_of(st.just(0.0), st.floats(1e-3, 10.0))
components = st.one_of(forward, st.floats(-10.0, -1e-3))


@given(x=forward, y=components, z=components, multiplier=st.one_of(st.just(0.0), st.floats(1e-6, 1.0)),
       cap=st.one_of(st.just(0.0), st.floats(1e-6, 20.0)))
def test_modulate_scales_along_nav2s_direction_to_the_slower_of_multiplier_and_cap(x, y, z, multiplier, cap):
    """A forward command comes out along nav2's direction (each component of ``linear`` by one common ratio) at the
    speed min(speed x multiplier, cap), the documented rule; the zero Twist when that is 0 and the command moves."""
    command = twist(x, y, z)
    published = modulate(command, multiplier, cap)
    speed = math.sqrt(x * x + y * y + z * z)  # the norm, computed apart from math.hypot
    expected = min(speed * multiplier, cap)
    if multiplier == 0 or cap == 0:
        assert published == m.Twist()
        return
    assert published.angular == ANGULAR
    out = published.linear
    assert math.sqrt(out.x ** 2 + out.y ** 2 + out.z ** 2) == pytest.approx(expected, rel=1e-9, abs=1e-300)
    if speed > 0:
        ratio = min(multiplier, cap / speed)
        for got, sent in ((out.x, x), (out.y, y), (out.z, z)):
            assert got == pytest.approx(sent * ratio, rel=1e-9, abs=1e-300)


# -- ModulatorCore: plan_timeout -----------------------------------------------------------------------------

def _report(core, t_ns: int) -> None:
    """A fresh pose and an empty perception report at ``t_ns``: only the plan can be stale."""
    core.on_pose(pose(t_ns), t_ns)
    core.on_detections(nobody(t_ns), t_ns)


@pytest.mark.parametrize("safety", ["envelope", "none"])
def test_a_plan_older_than_plan_timeout_stops_the_pod(safety):
    """plan_timeout 2 s (not the default 5): a plan exactly 2 s old still drives (nav2's command through); 1 ns older
    it is stale: reason and stopped plan-timeout, the zero Twist for nav2's command; a fresh plan drives again."""
    core = make_core(plan_timeout=2.0, safety=safety)
    core.on_plan(plan(T0), T0)
    edge = T0 + 2 * SECOND
    _report(core, edge)
    record = core.decide(edge)
    assert (record.reason, record.stopped) == ("no-pedestrian", None)
    assert core.on_cmd_vel(COMMAND, edge) == COMMAND
    stale = edge + 1
    _report(core, stale)
    record = core.decide(stale)
    assert (record.reason, record.stopped, record.action, record.speed_multiplier) == ("plan-timeout", "plan-timeout", "FAST", 1.0)
    assert core.on_cmd_vel(COMMAND, stale) == m.Twist()
    assert core.held == m.Twist(), "nav2 spoke since the decision before: the stop is published by the decision too"
    core.on_plan(plan(stale), stale)
    assert core.decide(stale).stopped is None and core.on_cmd_vel(COMMAND, stale) == COMMAND


def test_a_plan_is_as_old_as_its_stamp_for_plan_timeout():
    """A plan stamped 0.5 s before it arrived (within stamp_tolerance.past, 1 s) ages from its stamp: with
    plan_timeout 1 s it is stale 1 s + 1 ns after the stamp though it arrived only 0.5 s + 1 ns before."""
    core = make_core(plan_timeout=1.0)
    stamped, arrived = T0, T0 + SECOND // 2
    core.on_plan(plan(stamped), arrived)
    _report(core, stamped + SECOND)
    assert core.decide(stamped + SECOND).stopped is None
    _report(core, stamped + SECOND + 1)
    assert core.decide(stamped + SECOND + 1).stopped == "plan-timeout"


# -- ModulatorCore: a non-default slow_multiplier ------------------------------------------------------------

SLOW_MULTIPLIER = 0.3


def _slow_core(seed: int, safety: str = "none"):
    controller = {**default_config()["controller"], "seed": seed, "slow_multiplier": SLOW_MULTIPLIER}
    return make_core(safety=safety, controller=controller)


def test_a_non_default_slow_multiplier_reaches_cmd_vel():
    """slow_multiplier 0.3: a drawn SLOW publishes nav2's 0.2 m/s x 0.3 = 0.06 m/s (not the default 0.5's 0.1), angular
    unchanged; a drawn FAST publishes nav2's 0.2. The seeds draw both (the vehicle's strategy at the scene is mixed)."""
    actions = set()
    for seed in range(20):
        core = _slow_core(seed)
        core.on_pose(pose(T0), T0)
        core.on_plan(plan(T0), T0)
        walking_pedestrian(core, T0)
        record = core.decide(T0)
        assert record.game_played
        published = core.on_cmd_vel(COMMAND, T0)
        if record.action == "SLOW":
            assert record.speed_multiplier == SLOW_MULTIPLIER
            assert published.linear.x == pytest.approx(0.06, rel=1e-12) and published.angular == COMMAND.angular
        else:
            assert record.speed_multiplier == 1.0 and published == COMMAND
        actions.add(record.action)
        if actions == {"FAST", "SLOW"}:
            break
    assert actions == {"FAST", "SLOW"}


def test_a_failed_decision_is_slow_at_the_configured_slow_multiplier():
    """An exception in the decision code makes the period SLOW: the configured 0.3, so 0.2 m/s -> 0.06 m/s."""
    core = _slow_core(0)
    core.on_plan(plan(T0), T0)
    walking_pedestrian(core, T0)
    core.on_pose(pose(T0, x=5e7), T0)  # finite, so accepted; the controller rejects it (beyond 1e7 m)
    record = core.decide(T0)
    assert (record.reason, record.action, record.speed_multiplier) == ("error", "SLOW", SLOW_MULTIPLIER)
    assert core.on_cmd_vel(COMMAND, T0).linear.x == pytest.approx(0.06, rel=1e-12)

