"""The safety envelope in Crosswalk-v0 (``"safety": "envelope"``), on the real highway-env and gymnasium.

Contacts are read from highway-env's own crash flags; "could have stopped" is worked out here from
the kinematics (``v**2 / (2 a)`` against the distance to the crosswalk), not from the envelope.
"""

import os

os.environ["SDL_VIDEODRIVER"] = "dummy"  # before pygame is imported
os.environ["SDL_AUDIODRIVER"] = "dummy"

import sys
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from highway_env.vehicle.behavior import IDMVehicle
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import chicken_traffic  # noqa: F401  registers the environment
from chicken_traffic import ChickenInputError
from chicken_traffic.highway.envelope import acceleration_limit
from chicken_traffic.highway.pedestrian import Pedestrian

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
from highway_rollout import POLICIES, policy_function  # noqa: E402

ENV_ID = "chicken_traffic/Crosswalk-v0"
EMERGENCY_DECEL = IDMVehicle.ACC_MAX  # the default vehicle_emergency_decel_mps2
COUNTS = [f"{role}_{name}" for role in ("ego", "traffic")
          for name in ("collisions_vehicle_at_fault", "collisions_pedestrian_caused", "emergency_stops", "envelope_brakes")]

# Recorded with the code before the envelope existed (commit aaaad0a), actions [0, 1, 0, 0, 1] cycled:
# steps, ego crashed, every vehicle's x and speed and every pedestrian's y at the end. Episodes in
# which some agent played two games at once are left out: there the core's slowest-of-the-games
# rule (chicken_traffic.highway.games) differs from the most urgent game it replaced.
BEFORE = {
    ("default", 0): (8, False, [204.646, 120.908, 188.312, 198.928, 142.555], [9.271, 9.741, 1.759, -0.0, 8.953], [5.355, 7.472, -3.813]),
    ("default", 2): (8, True, [197.088, 128.304, 181.448, 142.84, 167.844], [3.06, 8.774, 3.544, 8.669, 4.602], [0.516, 6.435, 3.961]),
    ("default", 5): (10, True, [198.717, 168.955, 143.182, 134.873, 190.278], [4.807, 8.261, 9.123, 8.593, 6.662], [0.222]),
    ("default", 8): (12, False, [208.069, 178.449, 167.981, 191.972, 216.787], [5.733, 8.095, 7.132, 6.943, 9.727], []),
    ("default", 9): (8, True, [202.37, 191.328, 256.557, 173.95, 118.992], [4.243, -0.583, 9.999, 7.778, 9.489], [1.058, 6.486, 6.025]),
    ("default", 12): (12, False, [209.69, 170.1, 148.593, 180.374, 204.627], [5.733, 6.975, 8.233, 5.294, 0.0], [5.322, 5.368, 3.11, 7.84]),
    ("default", 14): (8, True, [200.726, 212.091, 150.356, 265.693, 160.534], [6.702, 9.468, 9.3, 10.0, 9.404], [-1.199, 8.807]),
    ("crowded", 31): (6, True, [197.72, 157.985, 179.447, 100.71, 124.952, 133.129, 92.886],
                      [9.288, 6.53, 4.089, 8.404, 9.664, 7.346, 8.475], [1.331, 1.099, -1.9, 1.952, 2.229, 2.183, 7.056]),
}
SCENES = {"default": {}, "crowded": {"pedestrians_count": 4, "pedestrian_rate": 0.5, "vehicles_count": 6}}


def make(**config):
    return gymnasium.make(ENV_ID, config=config)


def play(env, policy, seed, each_step=None):
    """One episode of ``policy`` (observation -> action); calls ``each_step(env, info)`` after every step."""
    obs, info = env.reset(seed=seed)
    for _ in range(1000):
        obs, _, terminated, truncated, info = env.step(policy(obs))
        if each_step is not None:
            each_step(env.unwrapped, info)
        if terminated or truncated:
            return info
    raise AssertionError("episode did not end")


def can_stop_before_crosswalk(vehicle, crosswalk) -> bool:
    """At its maximum deceleration, with the 1.5 frames highway-env adds to a stop and a contact."""
    front = vehicle.position[0] + vehicle.LENGTH / 2
    return crosswalk.x - crosswalk.width / 2 - front - 1.5 * vehicle.speed / 15 >= vehicle.speed**2 / (2 * EMERGENCY_DECEL)


def ego_blocks_a_pedestrian(base) -> bool:
    """The ego's body is on the crosswalk while a pedestrian's body is across its lane."""
    ego, crosswalk = base.vehicle, base.road.crosswalk
    on_crosswalk = (ego.position[0] + ego.LENGTH / 2 > crosswalk.x - crosswalk.width / 2
                    and ego.position[0] - ego.LENGTH / 2 < crosswalk.x + crosswalk.width / 2)
    return on_crosswalk and any(abs(p.position[1] - ego.position[1]) < (ego.WIDTH + Pedestrian.WIDTH) / 2 for p in base.road.pedestrians)


@pytest.mark.parametrize("scene, seed", sorted(BEFORE))
def test_none_reproduces_the_model_before_the_envelope(scene, seed):
    env = make(**SCENES[scene], safety="none")
    actions = iter([0, 1, 0, 0, 1] * 40)
    limits = []
    info = play(env, lambda obs: next(actions), seed, lambda base, info: limits.append(dict(base.road.envelope.limits)))
    road = env.unwrapped.road
    steps, crashed, xs, speeds, ys = BEFORE[scene, seed]
    assert (len(limits), info["crashed"]) == (steps, crashed)
    assert [v.position[0] for v in road.vehicles] == pytest.approx(xs, abs=1e-3)
    assert [v.speed for v in road.vehicles] == pytest.approx(speeds, abs=1e-3)
    assert [p.position[1] for p in road.pedestrians] == pytest.approx(ys, abs=1e-3)
    assert all(not step for step in limits)  # the envelope never limited anyone
    assert info["safety"] == "none" and all(info[k] == 0 for k in COUNTS if k.endswith(("emergency_stops", "envelope_brakes")))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31 - 1), policy=st.sampled_from(POLICIES), lanes=st.integers(1, 3), lane=st.integers(0, 2),
       pedestrians=st.integers(1, 4), vehicles=st.integers(0, 6))
def test_no_contact_a_vehicle_could_have_avoided(seed, policy, lanes, lane, pedestrians, vehicles):
    """Pedestrians who respect the envelope's assumption (FAST or SLOW, straight across, in sight from
    the start while every vehicle can still stop) are never touched, by the ego or the traffic."""
    env = make(lanes_count=lanes, ego_lane=min(lane, lanes - 1), pedestrians_count=pedestrians, vehicles_count=vehicles, pedestrian_rate=0.0)
    env.reset(seed=seed)
    base = env.unwrapped
    assume(all(can_stop_before_crosswalk(v, base.road.crosswalk) for v in base.road.vehicles))
    walked = set()

    def check(base, info):
        walked.update(p.speed_multiplier for p in base.road.pedestrians)
        assert not any(p.crashed for p in base.road.pedestrians) and not any(v.crashed for v in base.road.vehicles)

    info = play(env, policy_function(policy, np.random.default_rng(seed)), seed, check)
    assert walked <= {1.0, 0.5}  # they kept to the assumption: FAST or SLOW, never standing
    assert all(info[k] == 0 for k in COUNTS if "collisions" in k)


def test_without_the_envelope_the_same_scenes_do_crash():
    """The scenes of the property above are not harmless by themselves."""
    def crashes(safety):
        env = make(pedestrian_rate=0.0, safety=safety)
        return [play(env, policy_function("never-yield", None), seed)["pedestrian_crashes"] for seed in range(12)]

    assert sum(crashes("none")) >= 4 and sum(crashes("envelope")) == 0


CONTINUOUS = {"type": "ContinuousAction", "longitudinal": True, "lateral": False, "speed_range": [0, 12]}


@pytest.mark.parametrize("action_type, action", [({"type": "ChickenAction"}, 0), (CONTINUOUS, np.array([1.0], dtype=np.float32))],
                         ids=["always FAST", "always full acceleration"])
def test_the_shield_stops_an_ego_that_never_yields(action_type, action):
    """Whatever the agent asks, the ego keeps off the crosswalk while a pedestrian is across its lane,
    braking no harder than its maximum deceleration; without the shield the same ego crashes."""
    scene = {"action": action_type, "vehicles_count": 0, "pedestrian_rate": 0.0, "pedestrians_count": 2}
    shielded, crashes_without = make(**scene), 0
    for seed in range(10):
        speeds, blocked = [], []
        info = play(shielded, lambda obs: np.array(action), seed, lambda base, info: (speeds.append(base.vehicle.speed), blocked.append(ego_blocks_a_pedestrian(base))))
        assert info["passed"] and not info["crashed"] and info["pedestrian_crashes"] == 0 and not any(blocked)
        assert max(-np.diff([10.0, *speeds])) <= EMERGENCY_DECEL * 1.0 + 1e-6  # one decision period = 1 s
        crashes_without += play(make(**scene, safety="none"), lambda obs: np.array(action), seed)["crashed"]
    assert crashes_without >= 3


@pytest.mark.parametrize("ego_distance, too_late", [(10.0, True), (30.0, False)])
def test_a_pedestrian_seen_too_late_caused_the_contact_one_seen_in_time_is_stopped_for(ego_distance, too_late):
    """One lane, a pedestrian placed 0.5 m beyond the kerb to meet the ego: the ego cannot stop from
    10 m/s within 5.5 m (8.3 m at 6 m/s^2), but can within 25.5 m."""
    env = make(lanes_count=1, vehicles_count=0, pedestrians_count=1, pedestrian_rate=0.0, pedestrian_arrival_spread=0.0,
               ego_distance=[ego_distance, ego_distance])
    contacts = 0
    for seed in range(6):
        env.reset(seed=seed)
        assert can_stop_before_crosswalk(env.unwrapped.vehicle, env.unwrapped.road.crosswalk) is not too_late
        info = play(env, lambda obs: 0, seed)
        contacts += info["pedestrian_crashes"]
        assert info["ego_collisions_vehicle_at_fault"] == 0
        assert info["ego_collisions_pedestrian_caused"] == info["pedestrian_crashes"]
    assert (contacts > 0) is too_late


def test_acceleration_limit_reaches_the_cap_within_the_frame_braking_no_harder_than_allowed():
    assert acceleration_limit(cap=5.0, speed=10.0, decel=5.0, dt=1 / 15) == -5.0  # comfortable braking
    assert acceleration_limit(cap=0.0, speed=0.2, decel=6.0, dt=1 / 15) == pytest.approx(-3.0)  # the last bit of a stop
    assert acceleration_limit(cap=12.0, speed=10.0, decel=5.0, dt=1 / 15) == pytest.approx(30.0)  # room to speed up


@pytest.mark.parametrize("config, message", [({"safety": "on"}, "safety"), ({"vehicle_emergency_decel_mps2": 4.0}, "vehicle_emergency_decel_mps2"),
                                             ({"vehicle_decel_mps2": 0.0}, "vehicle_decel_mps2"), ({"envelope_assumption": "rss"}, "envelope_assumption"),
                                             ({"envelope_reaction_s": -1.0}, "envelope_reaction_s"), ({"envelope_stop_margin_m": float("nan")}, "envelope_stop_margin_m")])
def test_bad_envelope_settings_are_one_clear_error(config, message):
    with pytest.raises(ChickenInputError, match=message):
        make(**config)
