"""Pins of the pod's envelope geometry and verdict (``vehicle_io.envelope.PodEnvelope``), in-process, by hand.

The pod's default settings: width 0.9, pedestrian radius 0.25, band margin 0.3, so ``Z = 0.45 + 0.25 = 0.7`` (the
zone's half length along the plan at a right angle) and ``H = Z + 0.3 = 1.0`` (the band's half width); front 0.75,
length 1.5 (clearing a right-angled zone takes ``2 Z + 1.5 = 2.9``); FAST walk 0.4 m/s, minimum walking speed
0.05 m/s, perception timeout 1 s; maximum deceleration 1.0 m/s^2 (a pod at 0.2 m/s stops within
``0.2**2 / 2 = 0.02`` m), comfortable 0.5, stop margin 0.3, period and reaction 0.5 s. So a crossing at ``x`` on a plan
along +x from a pod at the origin is ``x - 0.75 - 0.7 = x - 1.45`` m ahead of the zone's near edge.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("cyclonedds")

from chicken_traffic.safety import BRAKE, COMMITTED, EMERGENCY, KEEP_OPTION  # noqa: E402
from vehicle_io.config import default_config  # noqa: E402
from vehicle_io.core import ModulatorCore  # noqa: E402
from vehicle_io.envelope import EnvelopeStatus, Pairs, PodEnvelope  # noqa: E402
from vehicle_io.tracking import Track  # noqa: E402

SECOND = 1_000_000_000
T0 = 1_700_000_000 * SECOND
STRAIGHT = np.array([(0.0, 0.0), (20.0, 0.0)])


@pytest.fixture
def pod() -> PodEnvelope:
    """The envelope the node builds from its default configuration (built afresh for each test, which is cheap, so that
    every test exercises ``PodEnvelope.from_config``)."""
    config = default_config()
    config["controller"]["seed"] = 0
    envelope = ModulatorCore(config).envelope
    assert envelope is not None
    return envelope


def track(x: float, y: float, velocity: tuple[float, float] | None = None, seen_ns: int = T0) -> Track:
    return Track((x, y), velocity, seen_ns, seen_ns)


def numbers(p: Pairs, i: int = 0) -> tuple[float, ...]:
    """Pair ``i``'s (vehicle_distance, clear_length, near, far, walk)."""
    return (p.vehicle_distance[i], p.clear_length[i], p.near[i], p.far[i], p.walk[i])


def test_the_default_band_and_zone_halves(pod: PodEnvelope) -> None:
    """Z = 0.9 / 2 + 0.25 = 0.7 and H = Z + 0.3 = 1.0 (see the module docstring)."""
    assert (pod.zone_half, pod.band_half) == pytest.approx((0.7, 1.0))


# -- the plan's shape -------------------------------------------------------------------------------------------

def test_a_bent_plan_keeps_its_corner(pod: PodEnvelope) -> None:
    """Plan (0,0) -> (1,1) -> (6,1); a pedestrian at (3,-1) walking north meets it at (3,1): 2 m along its line,
    sqrt(2) + 2 along the plan. Dropping the diagonal corner would put the crossing at (3, 0.5) on the chord."""
    plan = np.array([(0.0, 0.0), (1.0, 1.0), (6.0, 1.0)])
    p = pod.pairs((0.0, 0.0), plan, {"7": track(3.0, -1.0, (0.0, 0.4))}, T0)
    assert len(p) == 1
    assert numbers(p) == pytest.approx((math.sqrt(2) + 2 - 1.45, 2.9, 1.0, 3.0, 0.4))


def test_standing_pedestrians_are_placed_against_the_segment_they_are_beside(pod: PodEnvelope) -> None:
    """Plan along +x in three 2 m segments; people standing 2 m south of x = 1 (first segment) and x = 5 (third):
    each 2 m from the plan (band 1 m away, 3 m to its far side), 1 - 1.45 and 5 - 1.45 m ahead."""
    plan = np.array([(0.0, 0.0), (2.0, 0.0), (4.0, 0.0), (6.0, 0.0)])
    p = pod.pairs((0.0, 0.0), plan, {"a": track(1.0, -2.0), "b": track(5.0, -2.0)}, T0)
    assert p.track.tolist() == ["a", "b"]
    assert numbers(p, 0) == pytest.approx((-0.45, 2.9, 1.0, 3.0, 0.0))
    assert numbers(p, 1) == pytest.approx((3.55, 2.9, 1.0, 3.0, 0.0))


def test_an_oblique_crossing_of_a_diagonal_plan(pod: PodEnvelope) -> None:
    """Plan at 45 deg, a pedestrian heading at 105 deg (60 deg to the plan), 2 m before the point 4 m along the plan:
    |sin 60| = sqrt(3)/2 stretches the zone to 0.7 / sin and the band to 1.0 / sin."""
    sin = math.sqrt(3) / 2
    crossing = np.array([4 / math.sqrt(2), 4 / math.sqrt(2)])
    heading = np.array([math.cos(math.radians(105)), math.sin(math.radians(105))])
    start = crossing - 2 * heading
    p = pod.pairs((0.0, 0.0), np.array([(0.0, 0.0), (10.0, 10.0)]), {"7": track(*start, tuple(0.4 * heading))}, T0)
    zone, band = 0.7 / sin, 1.0 / sin
    assert len(p) == 1
    assert numbers(p) == pytest.approx((4 - 0.75 - zone, 2 * zone + 1.5, 2 - band, 2 + band, 0.4))


def test_a_pod_part_way_along_its_plan_measures_from_where_it_is(pod: PodEnvelope) -> None:
    """The pod at (2,0) on the plan along +x: a person standing at (8,-2) is 8 - 2 - 1.45 m ahead."""
    p = pod.pairs((2.0, 0.0), STRAIGHT, {"7": track(8.0, -2.0)}, T0)
    assert numbers(p) == pytest.approx((4.55, 2.9, 1.0, 3.0, 0.0))


def test_the_crossing_angle_is_taken_where_the_crossing_is(pod: PodEnvelope) -> None:
    """Plan (0,0) -> (4,0) -> (4,10), the pod at (2,0); a person at (6,3) walking west crosses the second leg at
    (4,3) at a right angle: 5 m ahead of the pod along the plan (2 + 3), 2 m along its line."""
    plan = np.array([(0.0, 0.0), (4.0, 0.0), (4.0, 10.0)])
    p = pod.pairs((2.0, 0.0), plan, {"7": track(6.0, 3.0, (-0.4, 0.0))}, T0)
    assert len(p) == 1
    assert numbers(p) == pytest.approx((5 - 1.45, 2.9, 1.0, 3.0, 0.4))


# -- who is walking, who is stale, who is in the band --------------------------------------------------------

def test_a_track_is_stale_only_after_the_perception_timeout(pod: PodEnvelope) -> None:
    """Seen at T0 walking north at (3,-2); exactly 1 s later it is still fresh (one crossing pair, its walk
    credited), 1 ns later it is stale: its line with no credit and a standing pair where it was."""
    tracks = {"7": track(3.0, -2.0, (0.0, 0.4))}
    fresh = pod.pairs((0.0, 0.0), STRAIGHT, tracks, T0 + SECOND)
    assert (len(fresh), fresh.stale.tolist(), fresh.walk.tolist()) == (1, [False], [0.4])
    stale = pod.pairs((0.0, 0.0), STRAIGHT, tracks, T0 + SECOND + 1)
    assert (len(stale), stale.stale.tolist(), stale.walk.tolist()) == (2, [True, True], [0.0, 0.0])


def test_the_minimum_walking_speed_itself_counts_as_walking(pod: PodEnvelope) -> None:
    """At exactly 0.05 m/s north the track is followed along its line (walk 0.05); just below it stands."""
    walking = pod.pairs((0.0, 0.0), STRAIGHT, {"7": track(3.0, -2.0, (0.0, 0.05))}, T0)
    assert (len(walking), walking.walk[0], walking.trusted[0]) == (1, pytest.approx(0.05), True)
    standing = pod.pairs((0.0, 0.0), STRAIGHT, {"7": track(3.0, -2.0, (0.0, 0.0499))}, T0)
    assert (len(standing), standing.walk[0], standing.trusted[0]) == (1, 0.0, False)


def test_one_approaching_inside_the_band_is_one_crossing_pair(pod: PodEnvelope) -> None:
    """0.8 m south of the plan walking north: its line crosses ahead of it, none behind; already in the band
    (0.8 < H) but its crossing accounts for it: no standing pair beside it. near = 0.8 - 1, far = 0.8 + 1."""
    p = pod.pairs((0.0, 0.0), STRAIGHT, {"7": track(3.0, -0.8, (0.0, 0.4))}, T0)
    assert len(p) == 1 and p.trusted.tolist() == [True]
    assert numbers(p) == pytest.approx((1.55, 2.9, -0.2, 1.8, 0.4))


def test_walking_along_the_plan_at_the_band_edge_is_no_pair(pod: PodEnvelope) -> None:
    """Walking west parallel to the plan (no crossing): at exactly H off the centre line it is outside the band
    ([-H, H) is open at H), a nanometre closer it stands in it."""
    edge = pod.band_half
    assert len(pod.pairs((0.0, 0.0), STRAIGHT, {"7": track(3.0, edge, (-0.4, 0.0))}, T0)) == 0
    inside = pod.pairs((0.0, 0.0), STRAIGHT, {"7": track(3.0, edge - 1e-9, (-0.4, 0.0))}, T0)
    assert len(inside) == 1 and inside.walk.tolist() == [0.0]


def test_a_fresh_tracks_age_widens_the_band_it_may_be_in(pod: PodEnvelope) -> None:
    """Seen 0.5 s ago (fresh), walking west 1.1 m off the plan: it may have walked 0.4 * 0.5 = 0.2 m since, so it
    counts as standing in the band widened to 1.2: near = 1.1 - 1.2, far = 1.1 + 1.2, its zone grown 0.2 too."""
    p = pod.pairs((0.0, 0.0), STRAIGHT, {"7": track(3.0, 1.1, (-0.4, 0.0))}, T0 + SECOND // 2)
    assert len(p) == 1 and p.stale.tolist() == [False]
    assert (p.near[0], p.far[0], p.zone_growth[0]) == pytest.approx((-0.1, 2.3, 0.2))


# -- the verdict ---------------------------------------------------------------------------------------------

def test_the_whole_status_of_a_kept_option(pod: PodEnvelope) -> None:
    """A person walking north 2 m south of the plan at x = 3; the pod at 0.2 m/s, 1.55 m before the zone: after one
    more 0.5 s at 0.2 it is 1.45 m out, 1.15 m beyond the 0.3 m margin, against a 0.02 m stop: the option is kept."""
    p = pod.pairs((0.0, 0.0), STRAIGHT, {"7": track(3.0, -2.0, (0.0, 0.4))}, T0)
    status = pod.decide(p, 0.2, 0.2, 0.2, "commanded")
    assert status == EnvelopeStatus(
        state=KEEP_OPTION, cap_mps=pytest.approx(0.2), message="keep-option for pedestrian 7: the pod can still stop before the conflict zone",
        clears=False, track="7", vehicle_distance_m=pytest.approx(1.55), clear_length_m=pytest.approx(2.9),
        pedestrian_near_m=pytest.approx(1.0), pedestrian_far_m=pytest.approx(3.0), pedestrian_inside=False, can_stop=True,
        stale=False, vehicle_speed_mps=0.2, speed_source="commanded", pairs=1)


def test_committed_to_a_walking_pedestrians_crossing_the_pod_clears_at_its_speed(pod: PodEnvelope) -> None:
    """A person walking north 1.5 m south of x = 1.46: the zone 0.01 m ahead, short of the 0.02 m the pod at 0.2 m/s
    needs to stop, the person 0.5 m short of the band: committed. Under a SLOW command (0.1) it holds its 0.2 and
    clears; a second person standing 1.2 m off the plan at x = 1.85 (0.40 m ahead: a brake alone) does not make it
    brake onto the crossing, being outside the band."""
    tracks = {"walker": track(1.46, -1.5, (0.0, 0.4))}
    alone = pod.decide(pod.pairs((0.0, 0.0), STRAIGHT, tracks, T0), 0.1, 0.2, 0.2, "commanded")
    assert (alone.state, alone.cap_mps, alone.clears, alone.can_stop) == (COMMITTED, pytest.approx(0.2), True, False)
    assert alone.vehicle_distance_m == pytest.approx(0.01)
    both = pod.decide(pod.pairs((0.0, 0.0), STRAIGHT, {**tracks, "ahead": track(1.85, -1.2)}, T0), 0.1, 0.2, 0.2, "commanded")
    assert (both.state, both.cap_mps, both.clears, both.track, both.pairs) == (COMMITTED, pytest.approx(0.2), True, "walker", 2)


def test_committed_beside_a_standing_pedestrian_goes_on_no_faster_than_commanded(pod: PodEnvelope) -> None:
    """A person standing 1.5 m beside x = 1.0 (zone 0.45 m behind the front: too late to stop, 0.5 m outside the
    band): committed, but only a bound on where the person could be, so the pod goes on at the SLOW 0.1, not 0.2."""
    status = pod.decide(pod.pairs((0.0, 0.0), STRAIGHT, {"bystander": track(1.0, -1.5)}, T0), 0.1, 0.2, 0.2, "commanded")
    assert (status.state, status.cap_mps, status.clears) == (COMMITTED, pytest.approx(0.1), False)


def test_of_pairs_capped_alike_the_most_constrained_describes_the_verdict(pod: PodEnvelope) -> None:
    """Two people standing on the plan: 0.03 m beyond the zone's reach at x = 1.48 (only the maximum deceleration
    stops the pod: emergency, cap 0) and 0.40 m at x = 1.85 (brake, cap 0). Both cap at 0: the emergency binds."""
    tracks = {"a": track(1.48, 0.0), "b": track(1.85, 0.0)}
    status = pod.decide(pod.pairs((0.0, 0.0), STRAIGHT, tracks, T0), 0.2, 0.2, 0.2, "commanded")
    assert (status.state, status.cap_mps, status.track) == (EMERGENCY, 0.0, "a")
    reverse = pod.decide(pod.pairs((0.0, 0.0), STRAIGHT, {"b": tracks["b"], "a": tracks["a"]}, T0), 0.2, 0.2, 0.2, "commanded")
    assert (reverse.state, reverse.track) == (EMERGENCY, "a")
    assert pod.decide(pod.pairs((0.0, 0.0), STRAIGHT, {"b": tracks["b"]}, T0), 0.2, 0.2, 0.2, "commanded").state == BRAKE


def test_a_speed_below_a_micrometre_per_second_is_standing(pod: PodEnvelope) -> None:
    """MIN_SPEED_MPS = 1e-6: that speed is kept as measured, anything below it reads 0."""
    p = pod.pairs((0.0, 0.0), STRAIGHT, {"7": track(4.0, -3.0)}, T0)
    assert pod.decide(p, 0.2, 0.2, 1e-6, "odometry").vehicle_speed_mps == 1e-6
    assert pod.decide(p, 0.2, 0.2, 0.99e-6, "odometry").vehicle_speed_mps == 0.0


def test_an_unmeasured_distance_is_reported_as_none_not_nan(pod: PodEnvelope) -> None:
    """A pair whose band edges are NaN (unseen: the worst case, standing in the band) has no near or far distance to
    report: None, as JSON carries it; the envelope itself counts the person inside."""
    nan = np.array([math.nan])
    p = Pairs(track=np.array(["x"], dtype=object), vehicle_distance=np.array([2.0]), clear_length=np.array([2.9]),
              zone_growth=np.array([0.0]), near=nan, far=nan, walk=np.array([0.0]), stale=np.array([False]),
              trusted=np.array([False]))
    status = pod.decide(p, 0.2, 0.2, 0.2, "commanded")
    assert (status.pedestrian_near_m, status.pedestrian_far_m, status.pedestrian_inside) == (None, None, True)
    assert status.vehicle_distance_m == pytest.approx(2.0) and status.clear_length_m == pytest.approx(2.9)
