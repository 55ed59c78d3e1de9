"""The crosswalk environment on the real highway-env and gymnasium."""

import os

os.environ["SDL_VIDEODRIVER"] = "dummy"  # before pygame is imported
os.environ["SDL_AUDIODRIVER"] = "dummy"

import math
import subprocess
import sys

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import chicken_traffic  # noqa: F401  registers the environment
from chicken_traffic import ChickenInputError, solve
from chicken_traffic.highway.env import CrosswalkEnv, pass_time
from chicken_traffic.highway.games import GAME_FEATURES
from chicken_traffic.highway.pedestrian import Pedestrian
from chicken_traffic.highway.vehicles import ChickenIDMVehicle
from chicken_traffic.solver import X, Y

ENV_ID = "chicken_traffic/Crosswalk-v0"
EMPTY = {"pedestrians_count": 0, "pedestrian_rate": 0.0, "vehicles_count": 0}
GAME = dict(zip(GAME_FEATURES, range(len(GAME_FEATURES)), strict=True))


def make(render_mode=None, **config):
    return gymnasium.make(ENV_ID, render_mode=render_mode, config=config)


def episode(env, actions, seed):
    """Observations, rewards and infos of one episode with a fixed action list (cycled)."""
    obs, info = env.reset(seed=seed)
    trace = [(obs, 0.0, info)]
    for step in range(100):
        obs, reward, terminated, truncated, info = env.step(actions[step % len(actions)])
        trace.append((obs, reward, info))
        if terminated or truncated:
            return trace, terminated
    raise AssertionError("episode did not end")


def run_python(code: str) -> str:
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    return result.stdout


def test_registered_on_import_with_both_id_forms():
    assert isinstance(gymnasium.make(ENV_ID).unwrapped, CrosswalkEnv)
    out = run_python("import gymnasium, sys\n"
                     "env = gymnasium.make('chicken_traffic:chicken_traffic/Crosswalk-v0')\n"
                     "print(type(env.unwrapped).__name__, 'chicken_traffic' in sys.modules)")
    assert out.split() == ["CrosswalkEnv", "True"]


def test_import_does_not_load_highway_env_and_stays_numpy_only_without_gymnasium():
    heavy = "[m for m in sys.modules if m.split('.')[0] in ('highway_env', 'pygame', 'pandas', 'matplotlib')]"
    out = run_python(f"import sys, chicken_traffic\nprint({heavy}, 'gymnasium' in sys.modules)")
    assert out.split() == ["[]", "True"]
    # a None entry in sys.modules makes `import gymnasium` fail as if it were not installed
    out = run_python("import sys\nsys.modules['gymnasium'] = None\nimport chicken_traffic\n"
                     "print(sorted({m.split('.')[0] for m, module in sys.modules.items() if module is not None} & {'gymnasium', 'highway_env', 'pygame', 'pandas', 'scipy'}))")
    assert out.strip() == "[]"


@pytest.mark.filterwarnings("ignore:.*Box observation space m..imum value is:UserWarning")  # highway-env's unbounded kinematics Box
def test_passes_gymnasium_env_checker():
    check_env(make().unwrapped, skip_render_check=True)
    check_env(make(render_mode="rgb_array").unwrapped, skip_render_check=False)


def test_spaces():
    env = make()
    assert env.action_space == gymnasium.spaces.Discrete(2)
    assert env.observation_space["kinematics"].shape == (8, 5)
    assert env.observation_space["game"].shape == (len(GAME_FEATURES),)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)


def test_reset_seed_makes_episodes_reproducible():
    env_a, env_b = make(pedestrian_rate=0.5), make(pedestrian_rate=0.5)
    actions = [0, 1, 1, 0, 1]
    trace_a, _ = episode(env_a, actions, seed=7)
    trace_b, _ = episode(env_b, actions, seed=7)
    assert len(trace_a) == len(trace_b)
    for (obs_a, reward_a, _), (obs_b, reward_b, _) in zip(trace_a, trace_b, strict=True):
        np.testing.assert_array_equal(obs_a["kinematics"], obs_b["kinematics"])
        np.testing.assert_array_equal(obs_a["game"], obs_b["game"])
        assert reward_a == reward_b
    other, _ = episode(env_b, actions, seed=8)
    assert not np.array_equal(other[0][0]["kinematics"], trace_a[0][0]["kinematics"])


def test_empty_road_costs_one_tick_per_step_until_the_ego_has_passed():
    env = make(**EMPTY, u_time=2.0)
    trace, terminated = episode(env, [0], seed=3)
    base = env.unwrapped
    start_distance = base.config["crosswalk_x"] - base.ego_start_x
    to_pass = start_distance + base.vehicle.LENGTH / 2 + base.config["crosswalk_width"] / 2
    steps = len(trace) - 1
    assert terminated and trace[-1][2]["passed"] and not trace[-1][2]["crashed"]
    assert steps == math.ceil(to_pass / base.config["vehicle_fast_speed"])
    assert [reward for _, reward, _ in trace[1:]] == [-2.0] * steps
    assert trace[-1][2]["delay"] == pytest.approx(0.0, abs=1e-9)
    assert not trace[-1][0]["game"].any()  # nobody to play with


def test_slow_costs_delay():
    trace, _ = episode(make(**EMPTY), [1], seed=3)
    fast, _ = episode(make(**EMPTY), [0], seed=3)
    assert len(trace) > len(fast)
    assert trace[-1][2]["delay"] > 2.0


def test_crash_with_a_pedestrian_costs_the_vehicle_penalty_and_ends_the_episode():
    # no game is ever interesting, so the pedestrian timed to meet the ego never slows; no envelope to stop the ego
    env = make(pedestrians_count=1, pedestrian_arrival_spread=0.0, pedestrian_rate=0.0, vehicles_count=0, pass_time=1e-6, vehicle_u_crash=50.0,
               safety="none")
    trace, terminated = episode(env, [0], seed=11)
    obs, reward, info = trace[-1]
    assert terminated and info["crashed"] and not info["passed"]
    assert reward == -1.0 - 50.0
    assert info["pedestrian_crashes"] == 1
    assert all(r == -1.0 for _, r, _ in trace[1:-1])


@pytest.mark.parametrize("beliefs", ["own", "shared"])
def test_game_state_is_the_core_decision_for_the_nearest_pedestrian(beliefs):
    env = make(pedestrians_count=1, pedestrian_arrival_spread=0.0, pedestrian_rate=0.0, vehicles_count=0, beliefs=beliefs)
    obs, info = env.reset(seed=5)
    game = obs["game"]
    decision = info["game"]
    assert game[GAME["conflict"]] == game[GAME["interesting"]] == 1.0
    assert decision["vehicle_boxes"] == math.floor(decision["vehicle_distance"] / 5.0)  # 10 m/s, 1 Hz: 5 m boxes
    assert decision["pedestrian_boxes"] == math.floor(decision["pedestrian_distance"] / 0.7)  # 1.4 m/s: 0.7 m boxes
    n = int(game[GAME["game_boxes"]])
    assert n == max(min(decision["vehicle_boxes"], decision["pedestrian_boxes"]), 2)
    if beliefs == "own":  # each its own symmetric game: vehicles 100 s, pedestrians 3 s
        vehicle_table, pedestrian_table = solve(100.0, size=n + 1).yield_prob, solve(3.0, size=n + 1).yield_prob
    else:  # one game, (pedestrian, vehicle) penalties
        vehicle_table = pedestrian_table = solve((3.0, 100.0), size=n + 1).yield_prob
    assert game[GAME["vehicle_yield_prob"]] == pytest.approx(vehicle_table[n, n, X], rel=1e-6)
    assert game[GAME["pedestrian_yield_prob"]] == pytest.approx(pedestrian_table[n, n, Y], rel=1e-6)
    pedestrian = env.unwrapped.road.pedestrians[0]
    assert decision["pedestrian_distance"] == pytest.approx(abs(pedestrian.position[1]))  # the ego's lane is y = 0


def test_default_pass_time_covers_the_bodies_touching():
    config = CrosswalkEnv.default_config()
    assert pass_time(config) == pytest.approx(((5 + 0.8) / 10 + (2 + 0.8) / 1.4) / 2)
    assert pass_time({**config, "pass_time": 0.3}) == 0.3


def test_pedestrians_and_traffic_play_fast_or_slow():
    env = make(pedestrians_count=3, pedestrian_rate=0.5, vehicles_count=4)
    pedestrian_speeds, multipliers = set(), set()
    for seed in range(4):
        env.reset(seed=seed)
        for _ in range(8):
            _, _, terminated, truncated, _ = env.step(0)
            road = env.unwrapped.road
            pedestrian_speeds |= {round(p.speed, 6) for p in road.pedestrians if not p.crashed}
            multipliers |= {v.speed_multiplier for v in road.vehicles if isinstance(v, ChickenIDMVehicle)}
            if terminated or truncated:
                break
    assert pedestrian_speeds == {1.4, 0.7}
    assert multipliers == {1.0, 0.5}


def test_pedestrians_arrive_at_the_configured_rate_and_leave_after_crossing():
    # 2 arrivals a second at 2 decisions a second: Poisson with mean 1 a step (a rate read per step
    # instead of per second gives 2). 160 steps: a total of 160 +- 3.5 sigma (sqrt(160) = 12.6), and a
    # per-step variance of 1 +- 3.3 sigma (sqrt(3 / 160) = 0.14; spawning one a step would give 0).
    env = make(pedestrians_count=0, pedestrian_rate=2.0, vehicles_count=0, duration=60, policy_frequency=2,
               simulation_frequency=2, ego_distance=[150.0, 150.0])
    per_step = []
    for seed in range(8):
        env.reset(seed=seed)
        road = env.unwrapped.road
        seen = set(map(id, road.pedestrians))
        for _ in range(20):
            env.step(0)
            now = set(map(id, road.pedestrians))
            per_step.append(len(now - seen))
            seen |= now
    assert len(per_step) == 160
    assert abs(sum(per_step) - 160) <= 44
    assert 0.55 < np.var(per_step) < 1.45
    low, high = road.crosswalk.road_edges
    assert all(low - 4 < p.position[1] < high + 4 for p in road.pedestrians)  # the crossed ones were removed
    assert make(**EMPTY).unwrapped.road.pedestrians == []


def test_pedestrians_appear_in_the_kinematics_observation_with_their_velocity():
    env = make(pedestrians_count=1, pedestrian_rate=0.0, vehicles_count=0, pedestrian_arrival_spread=0.0,
               observation={"type": "ChickenKinematics", "vehicles_count": 3, "features": ["presence", "x", "y", "vx", "vy"], "normalize": False, "absolute": True})
    obs, _ = env.reset(seed=2)
    rows = obs["kinematics"]
    pedestrian = env.unwrapped.road.pedestrians[0]
    assert rows[0, 3] == pytest.approx(10.0)  # the ego, along x
    assert rows[1, :3] == pytest.approx([1, *pedestrian.position], rel=1e-5)
    assert abs(rows[1, 4]) == pytest.approx(1.4, rel=1e-5) and rows[1, 3] == pytest.approx(0, abs=1e-5)


@pytest.mark.parametrize("action, space", [({"type": "DiscreteMetaAction", "target_speeds": [0, 5, 10]}, gymnasium.spaces.Discrete(5)),
                                           ({"type": "ContinuousAction"}, gymnasium.spaces.Box(-1, 1, (2,), np.float32))])
def test_highway_env_action_and_observation_types(action, space):
    env = make(action=action, observation={"type": "Kinematics"})
    obs, _ = env.reset(seed=0)
    assert env.action_space == space
    assert obs.shape == (5, 5)
    _, reward, _, _, info = env.step(env.action_space.sample())
    assert reward <= 0 and "game" in info


def test_rgb_array_frames_show_road_crosswalk_vehicles_and_pedestrians():
    env = make(render_mode="rgb_array", pedestrians_count=2, pedestrian_arrival_spread=0.0, vehicles_count=3, ego_distance=[40.0, 40.0])
    env.reset(seed=1)
    frame = env.render()
    base = env.unwrapped
    assert frame.shape == (base.config["screen_height"], base.config["screen_width"], 3) and frame.dtype == np.uint8
    surface = base.viewer.sim_surface

    def pixel(x, y):
        column, row = surface.pos2pix(x, y)
        return tuple(int(c) for c in frame[row, column])

    crosswalk = base.road.crosswalk
    road_middle = float(np.mean(crosswalk.road_edges))
    assert pixel(crosswalk.x - 8, road_middle + 1) == (100, 100, 100)  # highway-env's grey road
    edge_column = surface.pos2pix(crosswalk.x - crosswalk.width / 2, 0)[0]
    rows = slice(*sorted(surface.pos2pix(0, y)[1] for y in crosswalk.road_edges))
    assert (frame[rows, edge_column - 1:edge_column + 2] == 255).all(axis=-1).any(axis=1).mean() > 0.8  # white line across the road
    assert pixel(*base.vehicle.position) == (50, 200, 0)  # the ego, green
    traffic = [v for v in base.road.vehicles[1:] if surface.is_visible(v.position, margin=-20)]
    assert traffic
    assert all(pixel(*vehicle.position) == (100, 200, 255) for vehicle in traffic)  # IDM traffic, blue
    for pedestrian in base.road.pedestrians:
        assert pixel(*pedestrian.position) == (200, 200, 0)  # road objects, yellow


@pytest.mark.parametrize("config, message", [({"pedestrians_count": -1}, "pedestrians_count"), ({"ego_lane": 2}, "ego_lane"),
                                             ({"crosswalk_x": 500.0}, "crosswalk_x"), ({"ego_distance": [90.0, 50.0]}, "ego_distance"),
                                             ({"vehicle_u_crash": -1.0}, "u_crash"), ({"pedestrian_rate": float("nan")}, "pedestrian_rate"),
                                             ({"lane_count": 3}, r"^unknown highway env setting\(s\) lane_count; allowed: .*, lanes_count, "),
                                             ({"pass_time": 0.0}, r"'pass_time' must be a number in \(0, 1e\+13\] s or None or 'boxes' or 'bodies', got 0.0$")])
def test_bad_configuration_is_one_clear_error(config, message):
    with pytest.raises(ChickenInputError, match=message):
        make(**config)


def test_invalid_action_is_rejected():
    env = make()
    env.reset(seed=0)
    with pytest.raises(ChickenInputError, match="0 \\(FAST\\) or 1 \\(SLOW\\)"):
        env.step(2)


def test_pedestrian_is_a_highway_env_road_object():
    from highway_env.vehicle.objects import RoadObject

    env = make(pedestrians_count=1)
    env.reset(seed=0)
    pedestrian = env.unwrapped.road.pedestrians[0]
    assert isinstance(pedestrian, (Pedestrian, RoadObject)) and pedestrian in env.unwrapped.road.objects


def test_a_population_of_penalties_each_agent_its_own_draw():
    """Penalties drawn from a distribution: the same per seed, from its values, and the ego plays the
    symmetric game of its own draw (checked against the solver)."""
    from chicken_traffic.solver import X

    config = {"pedestrians_count": 3, "vehicle_u_crash": {"distribution": "choice", "values": [0.6, 1000.0]},
              "pedestrian_u_crash": {"distribution": "lognormal", "median": 3.0, "sigma": 0.8}}
    draws = []
    for _ in range(2):
        env = gymnasium.make("chicken_traffic/Crosswalk-v0", config=config).unwrapped
        env.reset(seed=3)
        games = []
        for _ in range(12):
            env.step(0)
            if env._decisions.ego is not None and env._decisions.ego.interesting:
                games.append(env._decisions.ego)
        ego_u = env.ego_u_crash()
        assert ego_u in (0.6, 1000.0)
        assert games, "the ego met a pedestrian in a game"
        for game in games:
            n = game.game_boxes
            assert game.vehicle_yield_prob == pytest.approx(solve(ego_u, n + 1).yield_prob[n, n, X], abs=1e-12)
        draws.append((ego_u, sorted(env._penalties["pedestrian"][1].values())))
    assert draws[0] == draws[1]
    assert len(set(draws[0][1])) == len(draws[0][1]) >= 3
    with pytest.raises(ChickenInputError, match="highway env setting 'beliefs' must be 'own' where vehicle_u_crash is a distribution"):
        gymnasium.make("chicken_traffic/Crosswalk-v0", config={**config, "beliefs": "shared"}).reset(seed=0)
