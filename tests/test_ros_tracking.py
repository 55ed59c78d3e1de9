"""vehicle_io.tracking: velocities from successive detections, the anonymous gate, freshness and forgetting (issue 15).

The smoothing weight is ``velocity_smoothing``, "the weight of the newest velocity estimate": with weight a the new
velocity is a x measured + (1 - a) x previous. Every older test used a = 0.5, where swapping a and 1 - a is
invisible; these use 0.2 and 0.8, with the exponential smoothing worked by hand. Boundaries (``gate``,
``forget_after_ns``, the ``fresh`` timeout, an equal stamp) are tested on both sides.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from vehicle_io.tracking import ANONYMOUS, PedestrianTracker

SECOND = 1_000_000_000
MS = 1_000_000


def tracker(smoothing: float = 0.5, gate: float = 1.0, forget_after_ns: int = 10 * SECOND) -> PedestrianTracker:
    return PedestrianTracker(smoothing=smoothing, gate=gate, forget_after_ns=forget_after_ns)


def walk(smoothing: float) -> PedestrianTracker:
    """Track "1" at (0, 0) at t = 0, (0, 0.1) at 0.1 s, (0.05, 0.1) at 0.2 s, (0.05, 0.2) at 0.4 s.

    Measured velocities: (0, 1) m/s over the first 0.1 s, (0.5, 0) over the next 0.1 s, (0, 0.5) over the last 0.2 s.
    """
    t = tracker(smoothing)
    for x, y, at in ((0.0, 0.0, 0), (0.0, 0.1, 100 * MS), (0.05, 0.1, 200 * MS), (0.05, 0.2, 400 * MS)):
        t.update([("1", x, y)], at, at)
    return t


@pytest.mark.parametrize("smoothing, second, third", [
    # a = 0.2: (0.2*0.5 + 0.8*0, 0.2*0 + 0.8*1) = (0.1, 0.8); then (0.2*0 + 0.8*0.1, 0.2*0.5 + 0.8*0.8) = (0.08, 0.74)
    (0.2, (0.1, 0.8), (0.08, 0.74)),
    # a = 0.8: (0.8*0.5 + 0.2*0, 0.8*0 + 0.2*1) = (0.4, 0.2); then (0.8*0 + 0.2*0.4, 0.8*0.5 + 0.2*0.2) = (0.08, 0.44)
    (0.8, (0.4, 0.2), (0.08, 0.44)),
    # a = 1: no smoothing, the latest measurement
    (1.0, (0.5, 0.0), (0.0, 0.5)),
])
def test_the_smoothing_weight_is_the_newest_measurements(smoothing, second, third):
    """The first velocity is the first measurement as it is, (0, 1), at any weight; each later one weighs the newest
    measurement by ``smoothing`` and the previous velocity by 1 - ``smoothing`` (values by hand above)."""
    t = tracker(smoothing)
    t.update([("1", 0.0, 0.0)], 0, 0)
    assert t.tracks["1"].velocity is None, "one position gives no velocity"
    t.update([("1", 0.0, 0.1)], 100 * MS, 100 * MS)
    assert t.tracks["1"].velocity == pytest.approx((0.0, 1.0), abs=1e-12)
    t.update([("1", 0.05, 0.1)], 200 * MS, 200 * MS)
    assert t.tracks["1"].velocity == pytest.approx(second, abs=1e-12)
    t.update([("1", 0.05, 0.2)], 400 * MS, 400 * MS)
    assert t.tracks["1"].velocity == pytest.approx(third, abs=1e-12)
    assert walk(smoothing).tracks["1"].velocity == pytest.approx(third, abs=1e-12)


@given(a=st.floats(0.01, 0.99), v1=st.floats(-2.0, 2.0), v2=st.floats(-2.0, 2.0))
def test_one_step_change_moves_the_velocity_by_the_weight(a, v1, v2):
    """A walker at v1 (m/s, along x) for two 0.5 s steps, then v2 for one: the velocity is v1 until the change, then
    v1 + a (v2 - v1), a of the way to the new speed (a = 1 would jump, a = 0 never move)."""
    t = tracker(a)
    x = 0.0
    for step, v in enumerate((None, v1, v1, v2)):
        x += 0.0 if v is None else 0.5 * v
        t.update([("w", x, 0.0)], step * SECOND // 2, step * SECOND // 2)
        if step == 2:
            assert t.tracks["w"].velocity[0] == pytest.approx(v1, abs=1e-9)
    assert t.tracks["w"].velocity == pytest.approx((v1 + a * (v2 - v1), 0.0), abs=1e-9)


def test_a_detection_stamped_as_the_last_carries_no_motion_but_refreshes_the_track():
    """dt == 0 (the same stamp again, another position): no velocity can be measured (no division by zero), the
    position stays, and the track is refreshed to the later ``seen_ns``; an earlier ``seen_ns`` never ages it."""
    t = tracker()
    t.update([("1", 0.0, 0.0)], SECOND, SECOND)
    t.update([("1", 0.0, 0.4)], 2 * SECOND, 2 * SECOND)  # 0.4 m/s
    t.update([("1", 5.0, 5.0)], 2 * SECOND, 3 * SECOND)
    track = t.tracks["1"]
    assert (track.position, track.velocity, track.stamp_ns, track.seen_ns) == ((0.0, 0.4), pytest.approx((0.0, 0.4)), 2 * SECOND, 3 * SECOND)
    t.update([("1", 5.0, 5.0)], SECOND, 2 * SECOND + SECOND // 2)  # older stamp, seen before the last: nothing changes
    assert (t.tracks["1"].position, t.tracks["1"].seen_ns) == ((0.0, 0.4), 3 * SECOND)
    t.update([("1", 0.0, 0.4)], 2 * SECOND + 1, 4 * SECOND)  # 1 ns later: a measurement (no motion), taken
    assert t.tracks["1"].stamp_ns == 2 * SECOND + 1 and t.tracks["1"].velocity == pytest.approx((0.0, 0.2))


def test_the_first_detection_records_its_stamp_and_when_it_was_seen():
    """A new track: the position, no velocity, the measurement's stamp and its ``seen_ns``, kept apart."""
    t = tracker()
    t.update([("9", 1.5, -2.5)], 7 * SECOND, 8 * SECOND)
    track = t.tracks["9"]
    assert (track.position, track.velocity, track.stamp_ns, track.seen_ns) == ((1.5, -2.5), None, 7 * SECOND, 8 * SECOND)


def test_given_velocities_are_taken_as_they_are_and_none_is_estimated():
    """A message carrying velocities (people_msgs, /yolo/detections_speed): each one replaces the track's velocity
    unsmoothed (weight 0.2 would give 0.2 x given + 0.8 x previous); a None among them is estimated as usual."""
    t = tracker(0.2)
    t.update([("a", 0.0, 0.0), ("b", 0.0, 0.0)], 0, 0)
    t.update([("a", 0.0, 0.1), ("b", 0.0, 0.1)], 100 * MS, 100 * MS)  # both measured at (0, 1)
    t.update([("a", 0.3, 0.1), ("b", 0.3, 0.1)], 200 * MS, 200 * MS, [(0.25, -0.5), None])
    a, b = t.tracks["a"], t.tracks["b"]
    assert (a.position, a.velocity, a.stamp_ns, a.seen_ns) == ((0.3, 0.1), (0.25, -0.5), 200 * MS, 200 * MS)
    # b: measured (0.3 / 0.1, 0) = (3, 0), smoothed 0.2 x (3, 0) + 0.8 x (0, 1) = (0.6, 0.8)
    assert b.position == (0.3, 0.1) and b.velocity == pytest.approx((0.6, 0.8), abs=1e-12)
    t.update([("c", 4.0, 4.0)], 300 * MS, 300 * MS, [(1.0, 0.0)])
    assert t.tracks["c"].velocity == (1.0, 0.0), "a new track takes a given velocity at once"


# -- freshness and forgetting --------------------------------------------------------------------------------

def test_fresh_includes_a_track_exactly_timeout_old_and_none_older_or_from_the_future():
    """Seen at 10 s, timeout 1 s: fresh at 10 s (age 0) and 11 s (age = timeout), not at 11 s + 1 ns, not at
    10 s - 1 ns (seen after now: the clock stepped back)."""
    t = tracker()
    t.update([("1", 0.0, 0.0)], 10 * SECOND, 10 * SECOND)
    assert list(t.fresh(10 * SECOND, SECOND)) == ["1"]
    assert list(t.fresh(11 * SECOND, SECOND)) == ["1"]
    assert t.fresh(11 * SECOND + 1, SECOND) == {}
    assert t.fresh(10 * SECOND - 1, SECOND) == {}
    assert t.fresh(11 * SECOND, SECOND)["1"] is t.tracks["1"]


def test_forget_keeps_a_track_exactly_forget_after_old_and_drops_an_older_one():
    """forget_after 2 s, "old" seen at 0: an update at 2 s keeps it (age = forget_after), one at 2 s + 1 ns drops it,
    the new detections kept; forget() alone does the same."""
    t = tracker(forget_after_ns=2 * SECOND)
    t.update([("old", 0.0, 0.0)], 0, 0)
    t.update([("new", 5.0, 5.0)], 2 * SECOND, 2 * SECOND)
    assert sorted(t.tracks) == ["new", "old"]
    t.update([("new", 5.0, 5.0)], 2 * SECOND + 1, 2 * SECOND + 1)
    assert sorted(t.tracks) == ["new"]
    u = tracker(forget_after_ns=2 * SECOND)
    u.update([("old", 0.0, 0.0)], 0, 0)
    u.forget(2 * SECOND)
    assert list(u.tracks) == ["old"]
    u.forget(2 * SECOND + 1)
    assert u.tracks == {}


# -- detections without an id --------------------------------------------------------------------------------

def test_anonymous_ids_are_numbered_from_one_with_the_documented_prefix():
    """The ids appear in the status record (pedestrian_track): "anonymous-1", "anonymous-2", ... in arrival order."""
    assert ANONYMOUS == "anonymous-"
    t = tracker(gate=0.5)
    t.update([("", 0.0, 0.0), ("", 3.0, 0.0)], 0, 0)
    t.update([("", 9.0, 9.0)], SECOND, SECOND)
    assert list(t.tracks) == ["anonymous-1", "anonymous-2", "anonymous-3"]
    assert [t.tracks[k].position for k in t.tracks] == [(0.0, 0.0), (3.0, 0.0), (9.0, 9.0)]


def test_the_gate_is_inclusive():
    """gate 5 m: a detection 5 m away (3-4-5) continues the track, velocity (3, 4) m/s over 1 s; one 5 m + a hair
    away starts a new track."""
    t = tracker(gate=5.0)
    t.update([("", 0.0, 0.0)], 0, 0)
    t.update([("", 3.0, 4.0)], SECOND, SECOND)
    assert list(t.tracks) == ["anonymous-1"] and t.tracks["anonymous-1"].velocity == pytest.approx((3.0, 4.0))
    t.update([("", 6.0, 8.0 + 1e-9)], 2 * SECOND, 2 * SECOND)
    assert list(t.tracks) == ["anonymous-1", "anonymous-2"]
    assert t.tracks["anonymous-1"].position == (3.0, 4.0)


@pytest.mark.parametrize("axis", [0, 1])
def test_an_anonymous_detection_continues_the_nearest_anonymous_track(axis):
    """Anonymous tracks at 0 and 1 m along x (or y), gate 1 m: a detection at 0.7 m continues the one at 1 (0.3 m
    away, not 0.7 m): velocity -0.3 m/s along that axis over 1 s; the other is untouched."""
    def point(d: float) -> tuple[float, float]:
        return (d, 0.0) if axis == 0 else (0.0, d)

    t = tracker(smoothing=1.0, gate=1.0)
    t.update([("", *point(0.0)), ("", *point(1.0))], 0, 0)
    t.update([("", *point(0.7))], SECOND, SECOND)
    assert len(t.tracks) == 2
    assert t.tracks["anonymous-2"].position == point(0.7) and t.tracks["anonymous-2"].velocity == pytest.approx(point(-0.3))
    assert t.tracks["anonymous-1"].position == point(0.0) and t.tracks["anonymous-1"].velocity is None


def test_an_infinite_gate_continues_any_anonymous_track_but_starts_one_when_there_is_none():
    """gate = inf (any distance): two detections with no track yet are two new tracks (before the fix both went to
    one track named "", the second pedestrian lost); a later detection 100 m away continues the nearer of them."""
    t = tracker(smoothing=1.0, gate=math.inf)
    t.update([("", 0.0, 0.0), ("", 5.0, 0.0)], 0, 0)
    assert list(t.tracks) == ["anonymous-1", "anonymous-2"]
    t.update([("", 105.0, 0.0)], SECOND, SECOND)
    assert list(t.tracks) == ["anonymous-1", "anonymous-2"] and t.tracks["anonymous-2"].velocity == pytest.approx((100.0, 0.0))


def test_one_message_never_puts_two_detections_on_one_track():
    """One anonymous track at 0; a message with two detections both within the gate of it: the first continues it, the
    second (the same track already claimed) starts "anonymous-2": two pedestrians stay two."""
    t = tracker(smoothing=1.0, gate=1.0)
    t.update([("", 0.0, 0.0)], 0, 0)
    t.update([("", 0.5, 0.0), ("", 0.2, 0.0)], SECOND, SECOND)
    assert t.tracks["anonymous-1"].position == (0.5, 0.0) and t.tracks["anonymous-1"].velocity == pytest.approx((0.5, 0.0))
    assert t.tracks["anonymous-2"].position == (0.2, 0.0) and t.tracks["anonymous-2"].velocity is None


def test_an_anonymous_detection_never_continues_a_named_track():
    """A tracker id is the tracker's: a detection without one next to track "7" (0.1 m, within the gate) starts an
    anonymous track, and "7" keeps its position."""
    t = tracker(gate=1.0)
    t.update([("7", 0.0, 0.0)], 0, 0)
    t.update([("", 0.1, 0.0)], SECOND, SECOND)
    assert sorted(t.tracks) == ["7", "anonymous-1"] and t.tracks["7"].position == (0.0, 0.0)


# -- the node's velocity_smoothing reaches the tracker (ModulatorCore, in-process) -----------------------------

def test_the_configured_velocity_smoothing_reaches_the_decision():
    """velocity_smoothing 0.2 in the node's configuration: the pedestrian walks (0, 1) m/s, then (0, 0.5) m/s; the
    decision's pedestrian_velocity is 0.2 x 0.5 + 0.8 x 1 = 0.9 m/s along y (0.5 would give 0.75, 0.8 0.6)."""
    pytest.importorskip("cyclonedds")
    from test_ros_safety import T0, detection, make_core, plan, pose

    core = make_core(safety="none", velocity_smoothing=0.2)
    for y, back in ((-1.0, 200 * MS), (-0.9, 100 * MS), (-0.85, 0)):
        core.on_detections(detection(T0 - back, 0.4, y), T0 - back)
    core.on_pose(pose(T0), T0)
    core.on_plan(plan(T0), T0)
    record = core.decide(T0)
    assert record.pedestrian_track == "7"
    assert record.pedestrian_velocity == pytest.approx((0.0, 0.9), abs=1e-9)
