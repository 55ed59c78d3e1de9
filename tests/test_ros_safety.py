"""Safety invariants of the modulator: never faster than nav2, angular untouched but in a stop, no crash on bad input.

The game's own behaviour is pinned with ``safety: none`` where a scene puts the crossing under the pod's nose (the
envelope would stop it); the envelope's is pinned in ``test_ros_envelope.py``."""

from __future__ import annotations

import logging
import math

import pytest
from hypothesis import example, given
from hypothesis import strategies as st

pytest.importorskip("cyclonedds")

from vehicle_io import messages as m  # noqa: E402
from vehicle_io.config import default_config  # noqa: E402
from vehicle_io.core import ModulatorCore  # noqa: E402
from vehicle_io.modulation import forward_speed, modulate  # noqa: E402
from vehicle_io.outputs import conflict_marker, diagnostics, game_info, status  # noqa: E402

SECOND = 1_000_000_000
T0 = 1_700_000_000 * SECOND

any_floats = st.floats(allow_nan=True, allow_infinity=True)
finite = st.floats(-1e3, 1e3)
twists = st.builds(m.Twist, linear=st.builds(m.Vector3, x=any_floats, y=any_floats, z=any_floats),
                   angular=st.builds(m.Vector3, x=any_floats, y=any_floats, z=any_floats))


def assert_not_faster(command: m.Twist, published: m.Twist) -> None:
    """Never faster than nav2, same signs; angular is nav2's unless the command is a stop (the zero Twist)."""
    for axis in "xyz":
        sent, got = getattr(command.linear, axis), getattr(published.linear, axis)
        assert abs(got) <= abs(sent) and (got == 0 or math.copysign(1, got) == math.copysign(1, sent))
    assert published == m.Twist() or published.angular == command.angular


finite_twists = st.builds(m.Twist, linear=st.builds(m.Vector3, x=finite, y=finite, z=finite),
                          angular=st.builds(m.Vector3, x=finite, y=finite, z=finite))


@given(command=finite_twists, multiplier=st.one_of(st.floats(allow_nan=True), st.sampled_from([0.5, 1.0])))
def test_modulate_never_faster_and_keeps_angular(command, multiplier):
    published = modulate(command, multiplier)
    assert_not_faster(command, published)
    if command.linear.x < 0:
        assert published == command
    elif not multiplier > 0:  # NaN, zero or negative: a bad multiplier stops (safety.clean_multiplier), it is never 1.0
        assert published == m.Twist()
    else:  # above 1 is clipped to 1
        assert published.linear.x == pytest.approx(command.linear.x * min(multiplier, 1.0)) and published.angular == command.angular


# -- the core fed arbitrary message sequences -------------------------------------------------------

def header(t_ns: int, frame: str = "map") -> m.Header:
    return m.Header(m.stamp(t_ns), frame)


frames = st.sampled_from(["map", "map", "odom", ""])
coordinates = st.one_of(finite, st.sampled_from([math.nan, math.inf, 5e7]))
xy_points = st.builds(lambda x, y: m.Point(x, y, 0.0), coordinates, coordinates)


@st.composite
def events(draw):
    kind = draw(st.sampled_from(["pose", "plan", "detections", "people", "cmd_vel", "tick"]))
    dt = draw(st.integers(0, SECOND // 2))
    frame = draw(frames)
    if kind == "pose":
        message = m.PoseWithCovarianceStamped(pose=m.PoseWithCovariance(m.Pose(draw(xy_points))))
    elif kind == "plan":
        message = m.Path(poses=[m.PoseStamped(pose=m.Pose(p)) for p in draw(st.lists(xy_points, max_size=5))])
    elif kind == "detections":
        message = m.Detection3DArray(detections=[
            m.Detection3D(bbox=m.BoundingBox3D(m.Pose(p)), id=i)
            for p, i in draw(st.lists(st.tuples(xy_points, st.sampled_from(["", "1", "2"])), max_size=3))
        ])
    elif kind == "people":
        message = m.People(people=[m.Person(name=i, position=p, velocity=v) for p, v, i in draw(
            st.lists(st.tuples(xy_points, xy_points, st.sampled_from(["", "1", "2"])), max_size=3))])
    else:
        message = draw(twists)
    return kind, dt, frame, message


@given(sequence=st.lists(events(), max_size=40), seed=st.integers(0, 2**31 - 1))
def test_core_never_raises_and_never_speeds_up(sequence, seed):
    """Arbitrary messages, the envelope on: nothing raises, every output is within nav2's command and the cap."""
    config = default_config()
    config["controller"]["seed"] = seed
    config.update(pedestrian_source="detections", speed_source="commanded")  # vision_msgs detections, no odometry
    core = ModulatorCore(config)
    now, last_nav2 = T0, m.Twist()
    for kind, dt, frame, message in sequence:
        now += dt
        if kind == "cmd_vel":
            published = core.on_cmd_vel(message, now)
            finite_command = all(math.isfinite(v) for v in (*vars(message.linear).values(), *vars(message.angular).values()))
            assert (published is None) == (not finite_command)
            if published is not None:
                last_nav2 = message
                assert_not_faster(message, published)
                verdict = core.current.envelope  # None before the first decision: nothing known, no cap
                cap = None if verdict is None else verdict.cap_mps
                assert cap is None or message.linear.x < 0 or forward_speed(published) <= cap * (1 + 1e-12)
        elif kind == "tick":
            record = core.decide(now)
            assert record.speed_multiplier in (1.0, 0.5)
            game_info(record, "map").serialize()  # every decision is publishable
            conflict_marker(record, "map", SECOND).serialize()
            diagnostics(record).serialize()
            status(record)
            if core.held is not None:  # a brake's own command: nav2's latest capped, or zero
                assert_not_faster(last_nav2, core.held)
        else:
            message.header = header(now, frame)
            getattr(core, f"on_{kind}")(message, now)


# -- missing inputs fail safe, property-tested --------------------------------------------------------------

TOLERANCE = default_config()["stamp_tolerance"]
skews = st.one_of(st.none(), st.integers(-2 * SECOND, SECOND // 2),  # None: unstamped
                  st.sampled_from([int(TOLERANCE["future"] * SECOND), int(TOLERANCE["future"] * SECOND) + 1, -SECOND, -SECOND - 1,
                                   2147483000 * SECOND - T0, -3600 * SECOND]))
near = st.floats(-3.0, 3.0)


@st.composite
def timed_events(draw):
    kind = draw(st.sampled_from(["pose", "plan", "detections", "cmd_vel", "cmd_vel", "tick", "tick"]))
    dt = draw(st.sampled_from([0, SECOND // 10, SECOND // 2, SECOND, 2 * SECOND, 6 * SECOND]) | st.integers(0, 2 * SECOND))
    if kind == "pose":
        message = m.PoseWithCovarianceStamped(pose=m.PoseWithCovariance(m.Pose(m.Point(draw(near), draw(near), 0.0))))
    elif kind == "plan":
        message = m.Path(poses=[m.PoseStamped(pose=m.Pose(m.Point(float(i), draw(near), 0.0))) for i in range(draw(st.integers(2, 4)))])
    elif kind == "detections":
        message = m.Detection3DArray(detections=[m.Detection3D(bbox=m.BoundingBox3D(m.Pose(m.Point(draw(near), draw(near), 0.9))), id=i)
                                                 for i in draw(st.lists(st.sampled_from(["", "1", "2"]), max_size=2))])
    else:
        message = draw(finite_twists)
    return kind, dt, draw(skews), message


@given(sequence=st.lists(timed_events(), max_size=40), seed=st.integers(0, 2**31 - 1), safety=st.sampled_from(["envelope", "none"]))
@example(sequence=[  # only poses stamped in 2038: the pose never came
    ("plan", 0, 0, m.Path(poses=[m.PoseStamped(pose=m.Pose(m.Point(float(i), 0.0, 0.0))) for i in range(2)])),
    ("detections", 0, 0, m.Detection3DArray()),
    ("pose", 0, 2147483000 * SECOND - T0, m.PoseWithCovarianceStamped()),
    ("tick", 0, None, None), ("cmd_vel", 0, None, m.Twist(m.Vector3(0.2, 0.0, 0.0), m.Vector3()))], seed=0, safety="envelope")
def test_an_input_silent_past_its_timeout_stops_the_pod(sequence, seed, safety):
    """Whatever arrives, with whatever stamps: at a decision where the pose, the plan or perception has sent nothing
    with a stamp within stamp_tolerance for longer than its timeout (or ever), every output until the next decision
    is the zero Twist, the decision's own included; where nav2 has been silent for cmd_vel_timeout, the decision
    publishes nothing or the zero Twist. Every output is within nav2's command throughout."""
    config = default_config()
    config["controller"]["seed"], config["safety"] = seed, safety
    config.update(pedestrian_source="detections", speed_source="commanded")  # vision_msgs detections; odometry: test_ros_pod
    core = ModulatorCore(config)
    timeouts = {"pose": config["pose_timeout"], "plan": config["plan_timeout"], "detections": config["perception_timeout"]}
    arrived: dict[str, int | None] = dict.fromkeys(timeouts)  # the latest arrival of a message with an acceptable stamp
    now, nav2_at, blind = T0, None, True  # before the first decision the pod stops
    for kind, dt, skew, message in sequence:
        now += dt
        if kind == "tick":
            core.decide(now)
            blind = any(at is None or now - at > timeouts[key] * SECOND for key, at in arrived.items())
            if blind:
                assert core.current.stopped is not None and core.held in (None, m.Twist())
            if nav2_at is None or now - nav2_at > config["cmd_vel_timeout"] * SECOND:
                assert core.current.nav2_silent and core.held in (None, m.Twist())
        elif kind == "cmd_vel":
            nav2_at, published = now, core.on_cmd_vel(message, now)
            assert_not_faster(message, published)
            if blind:
                assert published == m.Twist()
        else:
            stamp = 0 if skew is None else now + skew
            message.header = header(stamp)
            for detection in getattr(message, "detections", []):
                detection.header = header(stamp)
            getattr(core, f"on_{kind}")(message, now)
            if skew is None or -TOLERANCE["past"] * SECOND <= skew <= TOLERANCE["future"] * SECOND:
                arrived[kind] = now


def test_stamps_beyond_the_tolerance_are_dropped_and_counted(caplog):
    """stamp_tolerance (0.2 s ahead, 1 s behind by default), at its edges; a zero stamp is unstamped and taken."""
    core = make_core()
    future, past = int(0.2 * SECOND), SECOND
    for offset, taken in [(future, True), (future + 1, False), (-past, True), (-past - 1, False), (-3600 * SECOND, False)]:
        assert core.on_pose(pose(T0 + offset), T0) is taken, offset
    assert core.on_pose(m.PoseWithCovarianceStamped(m.Header(m.Time(0, 0), "map")), T0), "unstamped: its arrival counts"
    assert (core.stamp_rejected, core.dropped["pose"]) == (3, 3)
    assert "dropped a pose message: stamp +0.200 s from the node's clock, allowed -1.0 to +0.2 s (stamp_tolerance)" in caplog.text
    core.on_detections(detection(2147483000 * SECOND, 1.0, 1.0), T0)
    assert not core.tracker.tracks and core.stamp_rejected == 4
    assert core.decide(T0).stamp_rejected == 4 and core.current.dropped == 4


def test_an_input_is_as_old_as_its_stamp():
    """A pose measured 0.6 s before it arrived is 1 s old 0.4 s later (pose_timeout 1 s): stale just after."""
    core = make_core()
    core.on_plan(plan(T0), T0)
    core.on_detections(nobody(T0), T0)
    core.on_pose(pose(T0 - 6 * SECOND // 10), T0)
    assert core.decide(T0 + 4 * SECOND // 10).stopped is None
    core.on_detections(nobody(T0 + SECOND // 2), T0 + SECOND // 2)
    assert core.decide(T0 + 4 * SECOND // 10 + 1).stopped == "pose-timeout"


def test_the_clock_stepping_back_makes_every_input_stale():
    """Inputs taken before the node's clock stepped back look as if from the future: stale, a stop, until new ones come."""
    core = make_core()
    core.on_pose(pose(T0), T0)
    core.on_plan(plan(T0), T0)
    core.on_detections(nobody(T0), T0)
    assert core.decide(T0).stopped is None
    back = T0 - 60 * SECOND
    assert core.decide(back).stopped == "pose-timeout" and core.on_cmd_vel(COMMAND, back) == m.Twist()
    for handler, message in (("on_pose", pose(back)), ("on_plan", plan(back)), ("on_detections", nobody(back))):
        getattr(core, handler)(message, back)
    assert core.decide(back).stopped is None and core.on_cmd_vel(COMMAND, back) == COMMAND


def test_nav2_silence_gets_one_zero_twist_per_silence():
    core = make_core()
    core.on_pose(pose(T0), T0)
    core.on_plan(plan(T0), T0)
    core.on_detections(nobody(T0), T0)
    assert core.on_cmd_vel(COMMAND, T0) == m.Twist(), "before the first decision: a stop"
    core.decide(T0)
    assert (core.held, core.current.nav2_silent) == (None, False)
    assert core.on_cmd_vel(COMMAND, T0) == COMMAND
    core.decide(T0 + SECOND // 2)  # cmd_vel_timeout is 0.5 s: silent after it, not at it
    assert core.held is None and not core.current.nav2_silent
    core.decide(T0 + SECOND // 2 + 1)
    assert core.current.nav2_silent and core.held == m.Twist(), "the first decision after the timeout: the zero Twist"
    core.decide(T0 + SECOND // 2 + 2)
    assert core.held is None, "then nothing, as nav2's velocity smoother"
    assert core.on_cmd_vel(COMMAND, T0 + SECOND) == COMMAND
    core.decide(T0 + 2 * SECOND)
    assert core.held == m.Twist(), "a new silence, a new zero"


# -- the pass-through cases, the drops and the error path ---------------------------------------------

def make_core(**settings) -> ModulatorCore:
    config = default_config()
    config["controller"]["seed"] = 0
    # these tests drive vision_msgs detections and no odometry: the sources from before the pod's (issue 14)
    config.update(pedestrian_source="detections", speed_source="commanded")
    config.update(settings)
    return ModulatorCore(config)


def pose(t_ns: int, x: float = 0.0, y: float = 0.0, frame: str = "map") -> m.PoseWithCovarianceStamped:
    return m.PoseWithCovarianceStamped(header(t_ns, frame), m.PoseWithCovariance(m.Pose(m.Point(x, y, 0.0))))


def plan(t_ns: int, points=((0.0, 0.0), (10.0, 0.0)), frame: str = "map") -> m.Path:
    return m.Path(header(t_ns, frame), [m.PoseStamped(header(t_ns, frame), m.Pose(m.Point(x, y, 0.0))) for x, y in points])


def detection(t_ns: int, x: float, y: float, track: str = "7", frame: str = "map") -> m.Detection3DArray:
    return m.Detection3DArray(header(t_ns, frame), [m.Detection3D(header(t_ns, frame), [], m.BoundingBox3D(m.Pose(m.Point(x, y, 0.9))), track)])


def walking_pedestrian(core: ModulatorCore, t_ns: int) -> None:
    """A pedestrian crossing the path at x = 0.4 m at 0.4 m/s, arriving when the vehicle does (a game)."""
    core.on_detections(detection(t_ns - SECOND // 10, 0.4, -0.84), t_ns - SECOND // 10)
    core.on_detections(detection(t_ns, 0.4, -0.80), t_ns)


COMMAND = m.Twist(m.Vector3(0.2, 0.0, 0.0), m.Vector3(0.0, 0.0, 0.3))


def nobody(t_ns: int) -> m.Detection3DArray:
    """Perception's report of nobody in sight."""
    return m.Detection3DArray(header(t_ns), [])


@pytest.mark.parametrize("safety", ["envelope", "none"])
@pytest.mark.parametrize("missing, reason, stopped", [
    ("pose", "no-pose", "no-pose"), ("plan", "no-plan", "no-plan"), ("perception", "no-pedestrian", "no-perception"),
])
def test_a_missing_input_stops_the_pod(missing, reason, stopped, safety):
    """Without a pose, a plan, or any word from perception the node cannot see: the zero Twist, reversing included,
    published by the decision itself too; with the game's or the envelope's safety alike."""
    core = make_core(safety=safety)
    if missing != "pose":
        core.on_pose(pose(T0), T0)
    if missing != "plan":
        core.on_plan(plan(T0), T0)
    if missing != "perception":
        core.on_detections(nobody(T0), T0)
    core.on_cmd_vel(COMMAND, T0)
    record = core.decide(T0)
    assert (record.reason, record.action, record.game_played, record.stopped) == (reason, "FAST", False, stopped)
    assert core.held == m.Twist(), "nav2 spoke since the previous decision: the decision publishes the stop itself"
    assert core.on_cmd_vel(COMMAND, T0) == m.Twist()
    assert core.on_cmd_vel(m.Twist(m.Vector3(-0.2, 0.0, 0.0), m.Vector3()), T0) == m.Twist()
    info = game_info(record, "map")
    assert not info.game_played and not info.yielding and info.player1discrete == -1 and math.isnan(info.player1yieldprob)
    inputs = diagnostics(record).status[1]
    assert inputs.level == m.DiagnosticStatus.ERROR and inputs.message == f"stopped: {stopped}"


def test_nobody_in_sight_passes_nav2_through():
    core = make_core()
    core.on_pose(pose(T0), T0)
    core.on_plan(plan(T0), T0)
    core.on_detections(nobody(T0), T0)
    record = core.decide(T0)
    assert (record.reason, record.stopped) == ("no-pedestrian", None)
    assert core.on_cmd_vel(COMMAND, T0) == COMMAND
    assert diagnostics(record).status[1].level == m.DiagnosticStatus.OK


def test_before_the_first_decision_the_pod_stops():
    assert make_core().on_cmd_vel(COMMAND, T0) == m.Twist()


def test_stale_pedestrian_passes_through_and_a_stale_pose_stops():
    """The game alone: a stale track, perception still reporting, is no game (the envelope's view of it:
    test_ros_envelope); a stale pose (older than pose_timeout, 1 s) is a stop; a fresh one moves the pod again."""
    core = make_core(safety="none")
    core.on_pose(pose(T0), T0)
    core.on_plan(plan(T0), T0)
    walking_pedestrian(core, T0)
    assert core.decide(T0).reason == "game"
    later = T0 + int(1.2 * SECOND)  # the track is older than pedestrian_timeout (1 s), perception reports nobody
    core.on_pose(pose(later), later)
    core.on_detections(nobody(later), later)
    assert (core.decide(later).reason, core.current.stopped) == ("pedestrian-timeout", None)
    assert core.on_cmd_vel(COMMAND, later) == COMMAND
    stale = later + SECOND + 1  # the pose 1 s and 1 ns old
    core.on_detections(nobody(stale), stale)
    assert (core.decide(stale).reason, core.current.stopped) == ("pose-timeout", "pose-timeout")
    assert core.on_cmd_vel(COMMAND, stale) == m.Twist()
    core.on_pose(pose(stale), stale)
    assert core.decide(stale).stopped is None and core.on_cmd_vel(COMMAND, stale) == COMMAND


def test_a_game_modulates_by_the_drawn_action():
    actions = set()
    for seed in range(12):
        core = make_core(safety="none", controller={**default_config()["controller"], "seed": seed})
        core.on_pose(pose(T0), T0)
        core.on_plan(plan(T0), T0)
        walking_pedestrian(core, T0)
        record = core.decide(T0)
        assert record.game_played and record.reason == "game" and record.pedestrian_track == "7"
        assert record.vehicle_boxes == 5 and record.pedestrian_boxes == 4 and record.game_boxes == 4
        assert record.pedestrian_velocity == pytest.approx((0.0, 0.4))
        published = core.on_cmd_vel(COMMAND, T0)
        assert published.linear.x == pytest.approx(0.2 * record.speed_multiplier) and published.angular == COMMAND.angular
        reverse = m.Twist(m.Vector3(-0.2, 0.0, 0.0), m.Vector3(0.0, 0.0, 0.3))
        assert core.on_cmd_vel(reverse, T0) == reverse
        info = game_info(record, "map")
        assert info.yielding == (record.action == "SLOW") and info.player1yieldprob == record.vehicle_yield_prob
        assert (info.player1discrete, info.player2discrete) == (5, 4)
        actions.add(record.action)
    assert actions == {"FAST", "SLOW"}, "the vehicle's mixed strategy at (4, 4) draws both actions"


@pytest.mark.parametrize("bad, topic", [
    (lambda: pose(T0, math.nan, 0.0), "pose"),
    (lambda: pose(T0, frame="odom"), "pose"),
    (lambda: plan(T0, points=()), "plan"),
    (lambda: plan(T0, points=((1.0, 1.0),)), "plan"),
    (lambda: plan(T0, points=((1.0, 1.0), (1.0, 1.0))), "plan"),
    (lambda: plan(T0, points=((0.0, 0.0), (math.inf, 0.0))), "plan"),
    (lambda: detection(T0, math.nan, 1.0), "detections"),
    (lambda: detection(T0, 1.0, 1.0, frame="base_link"), "detections"),
])
def test_malformed_messages_are_dropped_with_one_log_line(bad, topic, caplog):
    core = make_core()
    with caplog.at_level(logging.WARNING, logger="vehicle_io"):
        getattr(core, f"on_{topic}")(bad(), T0)
    assert len(caplog.records) == 1 and topic in caplog.records[0].getMessage()
    assert core.dropped[topic] == 1
    assert core.pose is None and core.plan is None and not core.tracker.tracks
    assert core.decide(T0).dropped == 1


def test_an_exception_in_the_decision_code_means_slow_and_is_counted(caplog):
    core = make_core()
    core.on_plan(plan(T0), T0)
    walking_pedestrian(core, T0)
    core.on_pose(pose(T0, x=5e7), T0)  # finite, so accepted; the controller rejects it (beyond 1e7 m)
    with caplog.at_level(logging.ERROR, logger="vehicle_io"):
        record = core.decide(T0)
    assert (record.reason, record.action, record.speed_multiplier, record.errors) == ("error", "SLOW", 0.5, 1)
    assert len(caplog.records) == 1 and "ChickenInputError" in caplog.records[0].getMessage()
    assert core.on_cmd_vel(COMMAND, T0).linear.x == pytest.approx(0.1)
    assert game_info(record, "map").yielding
    core.on_pose(pose(T0), T0)  # the next period recovers, and the count stays
    record = core.decide(T0 + SECOND // 2)
    assert record.reason == "game" and record.errors == 1


@given(x=st.floats(-3, 3), y=st.floats(-3, 3), vx=st.floats(-1, 1), vy=st.floats(-1, 1), seed=st.integers(0, 1000),
       command=finite_twists)
def test_near_games_never_speed_up(x, y, vx, vy, seed, command):
    """Pedestrians around the vehicle's path, many of them in a game: the output is never faster than nav2."""
    core = make_core(controller={**default_config()["controller"], "seed": seed})
    core.on_pose(pose(T0), T0)
    core.on_plan(plan(T0, points=((0.0, 0.0), (2.0, 0.5), (4.0, 0.0))), T0)
    core.on_detections(detection(T0 - SECOND // 10, x - 0.1 * vx, y - 0.1 * vy), T0 - SECOND // 10)
    core.on_detections(detection(T0, x, y), T0)
    record = core.decide(T0)
    assert record.speed_multiplier == (0.5 if record.action == "SLOW" else 1.0)
    assert record.game_played or record.action == "FAST"
    assert_not_faster(command, core.on_cmd_vel(command, T0))


def test_people_messages_carry_the_velocity_used():
    """pedestrian_source: people takes people_msgs/People's velocities as they are: a game from one message."""
    core = make_core(pedestrian_source="people")
    core.on_pose(pose(T0), T0)
    core.on_plan(plan(T0), T0)
    people = m.People(header(T0), [m.Person("ana", m.Point(0.4, -0.8, 0.0), m.Point(0.0, 0.4, 0.0))])
    assert core.on_people(people, T0)
    record = core.decide(T0)
    assert record.reason == "game" and record.pedestrian_track == "ana" and record.pedestrian_velocity == (0.0, 0.4)
    assert (record.vehicle_boxes, record.pedestrian_boxes) == (5, 4)


def test_malformed_people_are_dropped_with_one_log_line(caplog):
    core = make_core(pedestrian_source="people")
    people = m.People(header(T0), [m.Person("bo", m.Point(0.4, -0.8, 0.0), m.Point(math.nan, 0.4, 0.0))])
    with caplog.at_level(logging.WARNING, logger="vehicle_io"):
        assert not core.on_people(people, T0)
    assert len(caplog.records) == 1 and "person 'bo' has NaN" in caplog.records[0].getMessage()
    assert core.dropped["people"] == 1 and not core.tracker.tracks


def test_the_watchdog_barks_every_poll_while_the_tick_stalls_and_counts_each_stall_once():
    import time

    from vehicle_io.node import TickWatchdog

    barks: list[float] = []
    watchdog = TickWatchdog(timeout_s=0.1, poll_s=0.02, on_stall=barks.append)
    watchdog.start()
    try:
        for _ in range(10):  # a healthy tick every 0.03 s: never late
            watchdog.beat()
            time.sleep(0.03)
        assert barks == [] and not watchdog.stalled
        time.sleep(0.3)  # stalled from 0.1 s on
        assert watchdog.stalled and watchdog.stalls == 1 and len(barks) >= 5 and all(b > 0.1 for b in barks)
        watchdog.beat()
        assert not watchdog.stalled
        time.sleep(0.2)
        assert watchdog.stalls == 2, "a second stall counts again"
    finally:
        watchdog.stop()
