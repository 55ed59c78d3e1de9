"""The safety envelope on the pod: its geometry and verdicts worked out by hand, its invariants property-tested
(never faster than nav2, the cap held while needed, stale perception never opening it), diagnostics, settings,
and the real node on loopback DDS stopping for a pedestrian who steps out late.

The pod's defaults (vehicle_io.config): width 0.9, pedestrian radius 0.25, band margin 0.3, so the band is
H = 0.45 + 0.25 + 0.3 = 1.0 m either side of the plan and bodies touch at Z = 0.7 m; the front is 0.75 m ahead
of the pose, the length 1.5 m; stop margin 0.3 m, decelerations 0.5 and 1.0 m/s^2, period = reaction = 0.5 s;
FAST 0.2 m/s (pod) and 0.4 m/s (pedestrian). For a crossing at arc x on a plan along +x from a pose at 0,
at 90°, the pod's front is d = x - 0.75 - 0.7 = x - 1.45 from the zone. At 0.2 m/s the pod keeps the option
to stop only while d >= 0.3 + 0.2 * 0.5 + 0.2**2 / (2 * 1.0) = 0.42 m; comfortable braking stops it within
0.2**2 / (2 * 0.5) = 0.04 m, maximum braking within 0.02 m.
"""

from __future__ import annotations

import json
import math
import signal
import time
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st

pytest.importorskip("cyclonedds")

from test_ros_safety import SECOND, T0, assert_not_faster, detection, finite_twists, header, make_core, plan, pose  # noqa: E402

from chicken_traffic.safety import BRAKE, COMMITTED, EMERGENCY, FREE, KEEP_OPTION  # noqa: E402
from vehicle_io import messages as m  # noqa: E402
from vehicle_io.config import load_config  # noqa: E402
from vehicle_io.envelope import EnvelopeStatus  # noqa: E402
from vehicle_io.outputs import diagnostics  # noqa: E402

FORWARD = m.Twist(m.Vector3(0.2, 0.0, 0.0), m.Vector3(0.0, 0.0, 0.3))
REVERSE = m.Twist(m.Vector3(-0.2, 0.0, 0.0), m.Vector3(0.0, 0.0, 0.3))
LONG_PLAN = ((0.0, 0.0), (20.0, 0.0))


def moving_pod(**settings):
    """A core with the pod at the origin on a plan along +x, perception reporting nobody, a first decision, and nav2
    commanding 0.2 m/s (passed on: commanded 0.2)."""
    core = make_core(**settings)
    core.on_pose(pose(T0), T0)
    core.on_plan(plan(T0, LONG_PLAN), T0)
    core.on_detections(m.Detection3DArray(header(T0), []), T0)
    core.decide(T0)
    assert core.on_cmd_vel(FORWARD, T0) == FORWARD
    return core


def seen(core, x: float, y: float, t_ns: int = T0, velocity: tuple[float, float] | None = None, track: str = "7") -> None:
    """A detection of ``track`` at (x, y) at ``t_ns``; with ``velocity``, a first one 0.1 s earlier gives it that velocity."""
    if velocity is not None:
        earlier = t_ns - SECOND // 10
        core.on_detections(detection(earlier, x - 0.1 * velocity[0], y - 0.1 * velocity[1], track), earlier)
    core.on_detections(detection(t_ns, x, y, track), t_ns)


def forward(command: m.Twist) -> float:
    return command.linear.x


# -- geometry, by hand ----------------------------------------------------------------------------------

def pairs_of(core, t_ns: int = T0):
    return core.envelope.pairs((0.0, 0.0), core.plan.value, core.tracker.tracks, t_ns)


def test_a_perpendicular_crossing():
    core = moving_pod()
    seen(core, 3.0, -2.0, velocity=(0.0, 0.4))
    p = pairs_of(core)
    assert len(p) == 1, "the line behind the pedestrian meets no plan: one pair"
    # zone 3 +- 0.7 along the plan, the front 0.75 ahead: 1.55 m to go, 0.7 * 2 + 1.5 = 2.9 to clear; band 2 -+ 1.0
    assert (p.vehicle_distance[0], p.clear_length[0], p.near[0], p.far[0], p.walk[0]) == pytest.approx((1.55, 2.9, 1.0, 3.0, 0.4))


def test_an_oblique_crossing_widens_band_and_zone():
    # heading 30° to the plan, crossing it at (3, 0) after 2 m: |sin| = 0.5 doubles both (H / 0.5 = 2, Z / 0.5 = 1.4)
    direction = (math.cos(math.pi / 6), math.sin(math.pi / 6))
    core = moving_pod()
    seen(core, 3.0 - 2 * direction[0], -2 * direction[1], velocity=(0.4 * direction[0], 0.4 * direction[1]))
    p = pairs_of(core)
    assert (p.vehicle_distance[0], p.clear_length[0], p.near[0], p.far[0]) == pytest.approx((3 - 0.75 - 1.4, 2.8 + 1.5, 0.0, 4.0))


def test_a_pedestrian_crossing_is_held_by_the_crossing_behind_it():
    # 0.5 m past the plan's centre line, walking on: the crossing is 0.5 m behind it, the band's far edge 0.5 m ahead
    core = moving_pod()
    seen(core, 3.0, 0.5, velocity=(0.0, 0.4))
    p = pairs_of(core)
    assert len(p) == 1 and (p.near[0], p.far[0], p.walk[0]) == pytest.approx((-1.5, 0.5, 0.4))


@pytest.mark.parametrize("velocity", [None, (0.0, 0.0), (0.02, 0.0)], ids=["seen-once", "standing", "slower-than-min-speed"])
def test_a_standing_pedestrian_may_set_off_toward_the_plan(velocity):
    core = moving_pod()
    seen(core, 3.0, -2.0, velocity=velocity)
    p = pairs_of(core)
    assert len(p) == 1 and (p.vehicle_distance[0], p.near[0], p.far[0], p.walk[0]) == pytest.approx((1.55, 1.0, 3.0, 0.0))


def test_walking_along_the_plan_inside_the_band_counts_as_standing_there():
    core = moving_pod()
    seen(core, 3.0, 0.2, velocity=(-0.4, 0.0))  # toward the pod in its lane: no crossing, but 0.2 m from the centre line
    p = pairs_of(core)
    assert len(p) == 1 and (p.near[0], p.far[0], p.walk[0]) == pytest.approx((-0.8, 1.2, 0.0))
    sidewalk = moving_pod()
    seen(sidewalk, 3.0, 2.0, velocity=(-0.4, 0.0))  # the same, 2 m to the side: its line never enters the band
    assert len(pairs_of(sidewalk)) == 0


def test_a_stale_track_grows_by_its_fast_speed():
    # seen walking 2 s ago (timeout 1 s): it may have walked on or turned, 0.4 * 2 = 0.8 m at most
    core = moving_pod()
    seen(core, 3.0, -2.0, velocity=(0.0, 0.4))
    p = pairs_of(core, T0 + 2 * SECOND)
    assert p.stale.tolist() == [True, True] and p.trusted.tolist() == [False, False]
    # along its line: the band grown to 1.8 m, no credit for walking on; the zone as seen
    assert (p.vehicle_distance[0], p.clear_length[0], p.zone_growth[0], p.near[0], p.far[0], p.walk[0]) == pytest.approx((1.55, 2.9, 0.0, 0.2, 3.8, 0.0))
    # standing where it was: the same band, and the zone grown too
    assert (p.vehicle_distance[1], p.clear_length[1], p.zone_growth[1], p.near[1], p.far[1], p.walk[1]) == pytest.approx((1.55, 2.9, 0.8, 0.2, 3.8, 0.0))
    # that zone 3 -+ 1.5: 0.75 m ahead of the front, 4.5 m to clear; at 0.2 m/s the pod stops within 0.02 m, beyond reach
    assert [list(a[1:]) for a in core.envelope.zone(p, 0.2)] == [pytest.approx([0.75]), pytest.approx([4.5])]


def test_perception_timeout_not_the_games_timeout_makes_a_track_stale_for_the_envelope():
    # seen 2 s ago: with perception_timeout 3 s it is still fresh for the envelope (no growth, its
    # walk credited), though the game (pedestrian_timeout 1 s) already plays without it
    core = moving_pod(perception_timeout=3.0)
    seen(core, 3.0, -2.0, velocity=(0.0, 0.4))
    p = pairs_of(core, T0 + 2 * SECOND)
    assert p.stale.tolist() == [False] and p.zone_growth.tolist() == [0.0]


def test_a_zone_grows_toward_the_pod_only_as_far_as_it_can_stop():
    # 1.0 m of growth on a zone 0.3 m ahead: its near edge stops where the pod at 0.2 m/s still stops (0.02 m),
    # its far edge grows the whole metre; a pod already past stopping (0.01 m out) keeps its zone's edge
    core = moving_pod()
    seen(core, 1.75, -2.0)
    p = replace(pairs_of(core), zone_growth=np.array([1.0]))
    assert [list(a) for a in core.envelope.zone(p, 0.2)] == [pytest.approx([0.02]), pytest.approx([0.3 + 2.9 + 1.0 - 0.02])]
    assert [list(a) for a in core.envelope.zone(replace(p, vehicle_distance=np.array([0.01])), 0.2)] == [
        pytest.approx([0.01]), pytest.approx([2.9 + 1.0])]


# -- verdicts at the pod's numbers, by hand --------------------------------------------------------------

@pytest.mark.parametrize("x, state, cap, level", [
    (1.45 + 0.45, KEEP_OPTION, 0.2, m.DiagnosticStatus.OK),  # d = 0.45 >= 0.42: one more period at 0.2 still stops
    (1.45 + 0.40, BRAKE, 0.0, m.DiagnosticStatus.WARN),  # 0.04 <= d < 0.42: braking at 0.5 m/s^2, 0.2 - 0.25 < 0
    (1.45 + 0.03, EMERGENCY, 0.0, m.DiagnosticStatus.ERROR),  # 0.02 <= d < 0.04: only the maximum stops it in time
    (1.20, EMERGENCY, 0.0, m.DiagnosticStatus.ERROR),  # d = -0.25: the front is in the zone and the person in the band
])
def test_a_pedestrian_standing_on_the_plan(x, state, cap, level):
    core = moving_pod()
    seen(core, x, 0.0)
    record = core.decide(T0)
    verdict = record.envelope
    assert (verdict.state, verdict.cap_mps, verdict.track, verdict.pedestrian_inside) == (state, pytest.approx(cap), "7", True)
    assert verdict.vehicle_distance_m == pytest.approx(x - 1.45) and verdict.vehicle_speed_mps == 0.2
    assert verdict.speed_source == "commanded" and (record.reason, record.action) == ("pedestrian-stationary", "FAST")
    held = core.held
    assert held == (m.Twist() if cap == 0 else None), "a brake or stop publishes the zero Twist itself"
    assert core.on_cmd_vel(FORWARD, T0) == (FORWARD if cap else m.Twist())
    assert core.on_cmd_vel(REVERSE, T0) == REVERSE, "reversing passes unchanged"
    status = diagnostics(record).status[0]
    values = {kv.key: kv.value for kv in status.values}
    assert status.level == level and values["state"] == state and values["can_stop"] == str(x - 1.45 >= 0.02).lower()
    assert values["vehicle_distance_m"] == f"{x - 1.45:.3f}" and values["cap_mps"] == f"{cap:.3f}" and status.message.startswith(state)


def test_beside_the_plan_and_past_it():
    far = moving_pod()
    seen(far, 4.0, -3.0)  # standing 3 m off: enters in 2 / 0.4 = 5 s; the pod is 2.55 m out, option kept
    assert (far.decide(T0).envelope.state, far.on_cmd_vel(FORWARD, T0)) == (KEEP_OPTION, FORWARD)
    # d = 0.40 < 0.42, where only a person who cannot come into the band lets the pod on
    past = moving_pod()
    seen(past, 1.85, 1.2, velocity=(0.0, 0.4))  # 0.2 m beyond the band's far edge, walking away: it does not come back
    assert past.decide(T0).envelope.state == FREE and past.on_cmd_vel(FORWARD, T0) == FORWARD
    worst = moving_pod(envelope={**load_config()["envelope"], "assumption": "worst-case"})
    seen(worst, 1.85, 1.2, velocity=(0.0, 0.4))  # RSS-like: it may turn back at once, 0.5 s from the band
    assert worst.decide(T0).envelope.state == BRAKE and worst.on_cmd_vel(FORWARD, T0) == m.Twist()


def test_a_silent_nav2_is_held_at_zero_and_reversing_is_not_repeated():
    core = moving_pod()
    seen(core, 1.85, 0.0)
    assert core.decide(T0).envelope.state == BRAKE and core.held == m.Twist()
    core.decide(T0 + SECOND // 2)  # no nav2 command since: held still the zero Twist, not nav2's old 0.2
    assert core.held == m.Twist()
    core.on_cmd_vel(REVERSE, T0 + SECOND)
    core.decide(T0 + SECOND)
    assert core.held is None, "nav2 reversing away: its own commands pass, none is repeated"


def test_without_pose_or_pedestrian_there_is_no_cap():
    core = make_core()
    assert core.decide(T0).envelope == EnvelopeStatus("inactive", message="inactive: no-pose")
    assert diagnostics(core.current).status[0].level == m.DiagnosticStatus.STALE
    core.on_pose(pose(T0), T0)
    core.on_plan(plan(T0, LONG_PLAN), T0)
    core.on_detections(m.Detection3DArray(header(T0), []), T0)
    assert core.decide(T0).envelope.state == FREE and core.on_cmd_vel(FORWARD, T0) == FORWARD
    off = make_core(safety="none")
    assert off.decide(T0).envelope.state == "off" and diagnostics(off.current).status[0].level == m.DiagnosticStatus.WARN


def test_committed_clears_at_nav2s_speed_despite_a_slow_draw():
    core = moving_pod()
    core.current = replace(core.current, action="SLOW", speed_multiplier=0.5, envelope=EnvelopeStatus(COMMITTED, cap_mps=0.2, clears=True))
    assert core.on_cmd_vel(FORWARD, T0) == FORWARD


def test_a_bystander_beside_the_pod_commits_it_to_nothing():
    """Standing 1.5 m beside the pod's front (closest point at arc 1.0: d = 1.0 - 1.45 = -0.45, too late to stop,
    0.5 m outside the band): only a bound on where it could be, so it does not make the pod clear past a second
    person standing 0.2 m outside the band 0.40 m ahead of the zone (d = 1.85 - 1.45), who needs a brake."""
    core = moving_pod()
    seen(core, 1.0, -1.5, track="bystander")
    alone = core.decide(T0).envelope
    assert (alone.state, alone.cap_mps, alone.clears) == (COMMITTED, 0.2, False), "it goes on at the command, no faster"
    seen(core, 1.85, -1.2, track="ahead")
    verdict = core.decide(T0).envelope
    assert (verdict.state, verdict.cap_mps, verdict.track) == (BRAKE, 0.0, "ahead")


def test_an_exception_in_the_envelope_stops_the_pod():
    core = moving_pod()
    seen(core, 4.0, -3.0)
    core.envelope = replace(core.envelope, stale_after_ns="not a number")  # a bug in the envelope's inputs
    record = core.decide(T0)
    assert (record.envelope.state, record.envelope.cap_mps, record.errors) == ("error", 0.0, 1)
    assert core.held == m.Twist() and core.on_cmd_vel(FORWARD, T0) == m.Twist()
    assert diagnostics(record).status[0].level == m.DiagnosticStatus.ERROR


# -- several pedestrians: the slowest ----------------------------------------------------------------------

def test_the_closest_pedestrian_binds_the_cap():
    core = moving_pod()
    seen(core, 4.0, -3.0, track="far")
    seen(core, 1.85, 0.0, track="near")
    verdict = core.decide(T0).envelope
    assert (verdict.state, verdict.cap_mps, verdict.track, verdict.pairs) == (BRAKE, 0.0, "near", 2)


def test_two_games_take_the_slowest_draw():
    """Two pedestrians in the same game (mirror images): SLOW when either uniform draw falls below the yield
    probability, as numpy's generator with the seed draws them (one per game, in order)."""
    outcomes = set()
    for seed in range(16):
        core = make_core(safety="none", controller={**load_config()["controller"], "seed": seed})
        core.on_pose(pose(T0), T0)
        core.on_plan(plan(T0), T0)
        seen(core, 0.4, -0.8, velocity=(0.0, 0.4), track="a")
        seen(core, 0.4, 0.8, velocity=(0.0, -0.4), track="b")
        record = core.decide(T0)
        assert record.game_played and record.vehicle_boxes == 5 and record.pedestrian_boxes == 4
        draws = np.random.default_rng(seed).random(2)
        assert record.action == ("SLOW" if draws.min() < record.vehicle_yield_prob else "FAST"), seed
        outcomes.add((record.action, int((draws < record.vehicle_yield_prob).sum())))
    assert {("SLOW", 1), ("FAST", 0)} <= outcomes, "both outcomes, and a single SLOW draw suffices"


# -- invariants, property-tested ------------------------------------------------------------------------------

nav2_commands = st.one_of(finite_twists, st.just(FORWARD), st.just(REVERSE))


@given(d=st.floats(-0.6, 0.41), offset=st.floats(-0.9, 0.9), steps=st.lists(st.lists(nav2_commands, max_size=4), min_size=1, max_size=8))
def test_the_stop_is_held_while_a_pedestrian_stands_in_the_band(d, offset, steps):
    """A pedestrian standing in the band (|offset| < H = 1.0) with the pod's front within 0.42 m of the zone (or in
    it): whatever nav2 sends, decision after decision, the pod is never commanded forward."""
    core = moving_pod()
    for step, commands in enumerate(steps):
        now = T0 + step * SECOND // 2
        core.on_pose(pose(now), now)
        seen(core, 1.45 + d, offset, now)
        verdict = core.decide(now).envelope
        assert verdict.cap_mps == 0.0, verdict
        if step == 0:  # the pod was moving: brake or emergency, which publish the stop themselves
            assert verdict.state in (BRAKE, EMERGENCY) and core.held == m.Twist()
        for command in commands:
            published = core.on_cmd_vel(command, now)
            assert_not_faster(command, published)
            assert published == (command if command.linear.x < 0 else m.Twist())


@given(x=st.floats(-2.0, 8.0), y=st.floats(-4.0, 4.0), vx=st.floats(-0.5, 0.5), vy=st.floats(-0.5, 0.5),
       age=st.floats(1.01, 120.0), speed=st.floats(0.0, 0.2))
@example(x=1.75, y=-3.0, vx=0.0, vy=0.0, age=2.0, speed=0.2)  # grown 0.8 m over a pod 0.3 m out: it must still stop
def test_a_stale_track_is_never_less_constraining_than_standing_there_now(x, y, vx, vy, age, speed):
    """The envelope's cap with a track unseen for ``age`` s is at most its cap with the same person seen standing
    at that place this instant, at any speed of the pod: stale perception never opens what a sighting would close."""
    stale, fresh = moving_pod(), moving_pod()
    seen(stale, x, y, velocity=(vx, vy))
    later = T0 + int(age * SECOND)
    seen(fresh, x, y, later, velocity=(0.0, 0.0))
    caps = [core.envelope.decide(pairs_of(core, later), 0.2, 0.2, speed, "commanded").cap_mps if len(pairs_of(core, later)) else math.inf
            for core in (stale, fresh)]
    assert caps[0] <= caps[1]


@given(x=st.floats(-2.0, 6.0), y=st.floats(-4.0, 4.0), vx=st.floats(-0.5, 0.5), vy=st.floats(-0.5, 0.5),
       gaps=st.lists(st.floats(0.05, 20.0), min_size=1, max_size=10), commands=st.lists(nav2_commands, max_size=10))
@example(x=2.45, y=-4.0, vx=0.0, vy=0.0, gaps=[2.0, 1.0, 1.0], commands=[])  # the grown zone reaches the standing pod
@example(x=0.0, y=-2.0, vx=0.2828, vy=0.2828, gaps=[0.5, 0.6], commands=[])  # crossing ahead at 45°, closest point behind
def test_stale_perception_never_reopens_a_stop(x, y, vx, vy, gaps, commands):
    """Perception falls silent after one sighting: the pose keeps coming, nav2 keeps commanding. Once the envelope has
    stopped the pod at the game's FAST command, no stale decision (no game: FAST) lets it move forward again; the
    track is never forgotten while nothing reports. (A fresh SLOW draw may keep the option at half speed: not checked.)
    ``perception_timeout`` is set beyond the run: perception's silence would stop the pod before the envelope (and
    the pod, standing, then reads as able to stop anywhere); this pins the envelope's own stop beneath that one."""
    core = moving_pod(perception_timeout=1e6)
    seen(core, x, y, velocity=(vx, vy))
    now, stopped = T0, False
    for gap, command in zip(gaps, [*commands, *[FORWARD] * len(gaps)]):
        now += int(gap * SECOND)
        core.on_pose(pose(now), now)
        core.on_plan(plan(now, LONG_PLAN), now)  # nav2 replans: the plan never times out here
        record = core.decide(now)
        published = core.on_cmd_vel(command, now)
        assert_not_faster(command, published)
        if stopped and record.reason == "pedestrian-timeout":
            assert record.envelope.cap_mps == 0.0 and forward(published) <= 0.0, record.envelope
        stopped = stopped or (record.envelope.cap_mps == 0.0 and record.action == "FAST")
    assert core.tracker.tracks, "nothing reported: the track is still there"


def test_a_stale_track_comes_to_block_the_plan_and_is_forgotten_only_when_perception_reports():
    core = moving_pod()
    seen(core, 4.0, -3.0)
    assert core.decide(T0).envelope.state == KEEP_OPTION
    later = T0 + 6 * SECOND  # grown by 0.4 * 6 = 2.4 m: band 3.4 m (it may be on the plan), zone 3.1 m: d = 4 - 0.75 - 3.1
    core.on_pose(pose(later), later)
    core.on_plan(plan(later, LONG_PLAN), later)
    record = core.decide(later)
    assert (record.reason, record.action) == ("pedestrian-timeout", "FAST"), "for the game a stale track is no game"
    verdict = record.envelope
    assert (verdict.state, verdict.cap_mps, verdict.stale, verdict.pedestrian_inside) == (BRAKE, 0.0, True, True)
    assert verdict.vehicle_distance_m == pytest.approx(0.15) and core.on_cmd_vel(FORWARD, T0) == m.Twist()
    much_later = later + 100 * SECOND
    core.on_pose(pose(much_later), much_later)
    core.on_plan(plan(much_later, LONG_PLAN), much_later)
    assert core.decide(much_later).envelope.cap_mps == 0.0, "silent perception: still possibly there"
    core.on_detections(m.Detection3DArray(header(much_later), []), much_later)  # perception reports: nobody
    assert core.decide(much_later).envelope == EnvelopeStatus(FREE, message="no pedestrian tracked")
    assert core.on_cmd_vel(FORWARD, much_later) == FORWARD


@given(command=finite_twists, multiplier=st.floats(allow_nan=True), cap=st.one_of(st.floats(allow_nan=True), st.just(math.inf)))
def test_modulate_holds_the_cap(command, multiplier, cap):
    from vehicle_io.modulation import forward_speed, modulate

    published = modulate(command, multiplier, cap)
    assert_not_faster(command, published)
    if command.linear.x >= 0:
        # relative rounding, plus 1e-300 m/s absolute: a subnormal cap (2.2e-311) keeps only a few digits
        assert forward_speed(published) <= (cap if cap >= 0 else 0.0) * (1 + 1e-12) + 1e-300
        if not cap > 0:  # NaN, zero or negative: a stop
            assert published == m.Twist()


# -- settings (bad values: test_ros_config) -------------------------------------------------------------------

def test_reaction_defaults_to_the_update_period():
    assert make_core(update_period=0.25).envelope.kinematics["reaction_s"] == 0.25
    assert make_core(envelope={**load_config()["envelope"], "reaction": 0.8}).envelope.kinematics["reaction_s"] == 0.8


# -- replay ----------------------------------------------------------------------------------------------------

def test_a_recording_from_before_the_envelope_replays_without_it(tmp_path):
    """Settings without ``safety`` and statuses without ``envelope``, as the node wrote them before: replayed with
    ``safety: none``, identical (with the envelope this collision course would be stopped: other commands)."""
    from vehicle_io.config import default_config, merge
    from vehicle_io.core import ModulatorCore
    from vehicle_io.recording import McapRecorder
    from vehicle_io.replay import replay

    old = default_config()
    old["controller"]["seed"], old["plan_timeout"] = 3, None  # a plan never expired then
    added = ("safety", "envelope", "vehicle", "pedestrian_radius", "cmd_vel_timeout", "stamp_tolerance", "watchdog_timeout",
             "pedestrian_class_names", "speed_slop", "speed_source", "odom_timeout", "discovery_timeout")  # since then
    for key in added:
        del old[key]
    for key in ("diagnostics", "detections_speed", "odom"):
        del old["topics"][key]
    old["pedestrian_source"] = "detections"
    defaults = default_config()
    node = ModulatorCore(merge(old, {"safety": "none", "plan_timeout": math.inf, "speed_source": "commanded",
                                     **{key: defaults[key] for key in added if key not in ("safety", "speed_source")}}))
    recorder = McapRecorder(tmp_path / "old.mcap", old)
    topics = old["topics"]

    def take(key: str, message, now: int) -> None:
        recorder.write(topics[key], message, now)
        getattr(node, f"on_{key}")(message, now)

    for step in range(6):
        now = T0 + step * 3 * SECOND  # 3 s apart: the plan of the first step is older than today's plan_timeout by the third
        take("pose", pose(now, x=0.02 * step), now)
        if step == 0:
            take("plan", plan(now), now)
        take("detections", detection(now - SECOND // 10, 0.4, -0.84), now - SECOND // 10)  # a collision course, a game
        take("detections", detection(now, 0.4, -0.80), now)
        status = node.decide(now).to_dict()
        for key in ("envelope", "stopped", "nav2_silent", "stamp_rejected"):  # fields it did not have
            del status[key]
        if node.held is not None:  # as the node does: the decision's own command before its status
            recorder.write(topics["cmd_vel_out"], node.held, now)
        recorder.write(topics["status"], m.String(json.dumps(status)), now)
        recorder.write(topics["cmd_vel_out"], node.on_cmd_vel(FORWARD, now), now)
        recorder.write(topics["cmd_vel"], FORWARD, now)
    recorder.close(complete=True)
    report = replay(tmp_path / "old.mcap")
    # nav2 is 3 s silent before each decision: each publishes the zero Twist first, then nav2's command is modulated
    assert (report.decisions, report.identical, report.commands, report.identical_commands) == (6, 6, 12, 12), report.mismatches
    assert [row["reason"] for row in report.rows] == ["game"] * 6, "the plan never expires, as then"


# -- the node on loopback DDS ------------------------------------------------------------------------------------

def test_the_node_stops_for_a_pedestrian_who_steps_out_late(tmp_path, monkeypatch):
    """The pod drives at nav2's 0.2 m/s (its pose integrates the node's output); when its front is already in the
    zone of x = 2 (from x = 0.6: d = 2 - 0.6 - 1.45 = -0.05), a pedestrian steps out 0.5 m from the plan and walks
    across at 0.4 m/s. Inside the band and too late to stop: an emergency, zero cmd_vel and level ERROR on
    /diagnostics, held without nav2 and until the pedestrian is past the band (y >= 1.0), then nav2's speed again."""
    from test_ros_node import DOMAINS, finish, start_node

    from vehicle_io.peer import Peer
    from vehicle_io.replay import replay
    from vehicle_io.transport_cyclone import loopback_config

    monkeypatch.setenv("CYCLONEDDS_URI", loopback_config())
    domain = next(DOMAINS)
    record = tmp_path / "envelope.mcap"
    process = start_node(domain, record, 20.0)
    peer = Peer(domain)
    try:
        assert peer.wait_connected(10.0)
        x, speed, outputs, levels, appeared = 0.4, 0.0, [], [], None
        path = m.Path(header(time.time_ns()), [m.PoseStamped(pose=m.Pose(m.Point(0.5 * i, 0.0, 0.0))) for i in range(13)])
        last = time.monotonic()
        deadline = last + 12.0
        silent_until = None
        while time.monotonic() < deadline:
            now = time.monotonic()
            x, last = x + speed * (now - last), now
            stamp = header(time.time_ns())
            path.header = stamp
            peer.publish("pose", m.PoseWithCovarianceStamped(stamp, m.PoseWithCovariance(m.Pose(m.Point(x, 0.0, 0.0)))))
            peer.publish("plan", path)
            if appeared is None and x >= 0.6:
                appeared = now
            walked = -0.5 + 0.4 * (now - appeared) if appeared is not None else None
            people = [] if walked is None else [m.Detection3D(stamp, [], m.BoundingBox3D(m.Pose(m.Point(2.0, walked, 0.9))), "42")]
            peer.publish("detections", m.Detection3DArray(stamp, people))  # perception reports, nobody at first
            if silent_until is None and levels and levels[-1][1] == m.DiagnosticStatus.ERROR:
                silent_until = now + 0.5  # nav2 falls silent for half a second: the stop must still be published
            if silent_until is None or now > silent_until:
                peer.publish("cmd_vel", FORWARD)
            for output in peer.take("cmd_vel_out"):
                outputs.append((now, walked, output))
                speed = forward(output)
            levels += [(now, array.status[0].level, {kv.key: kv.value for kv in array.status[0].values}) for array in peer.take("diagnostics")]
            if walked is not None and walked > 1.3 and outputs and forward(outputs[-1][2]) > 0:
                break
            time.sleep(0.03)
    finally:
        peer.close()
        process.send_signal(signal.SIGINT)
        returncode, stderr = finish(process, 15.0)
    assert returncode == 0, stderr
    assert appeared is not None, "the pod never reached x = 0.6"
    errors = [values for _, level, values in levels if level == m.DiagnosticStatus.ERROR]
    assert errors and errors[0]["state"] == EMERGENCY and errors[0]["track"] == "42" and errors[0]["pedestrian_inside"] == "true"
    assert -0.2 < float(errors[0]["vehicle_distance_m"]) < 0.0 and errors[0]["can_stop"] == "false"
    assert errors[0]["speed_source"] == "commanded"
    first_stop = next(t for t, walked, o in outputs if walked is not None and o == m.Twist())  # not the stops before the first decisions
    assert first_stop - appeared < 0.5, "within a few periods of 0.1 s"
    held = [o for t, walked, o in outputs if first_stop <= t and walked is not None and walked < 1.0]
    assert held and all(o == m.Twist() for o in held), "nothing but zero while the pedestrian is in the band"
    silence = [t for t, walked, o in outputs if silent_until is not None and silent_until - 0.5 < t <= silent_until]
    assert len(silence) >= 2, "decisions publish the stop while nav2 is silent"
    released = [(walked, o) for _, walked, o in outputs if walked is not None and walked > 1.05]
    assert released and forward(released[-1][1]) == pytest.approx(0.2), "past the band: nav2's speed again"
    assert {level for _, level, _ in levels} >= {m.DiagnosticStatus.OK, m.DiagnosticStatus.ERROR}
    report = replay(record)
    assert report.decisions > 20 and report.identical == report.decisions, report.mismatches
    assert report.commands > 20 and report.identical_commands == report.commands
