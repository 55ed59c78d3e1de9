"""Pins of the highway-env adapter's vehicles and of the ego's most urgent game (issue 15).

``ChickenIDMVehicle``'s SLOW is checked against a second method, highway-env's own IDMVehicle
whose target speed is already ``multiplier * target_speed`` in the same scene: the class docstring
says SLOW is exactly that IDM acceleration (when below plain IDM's). A NaN multiplier is documented
(``safe_multiplier``, the class docstring) as 0: stop, not plain IDM as the issue recalled the
adapter's old rule. The ego's observed game (``CrosswalkGames.play``) is the fewest game boxes,
ties broken by the closest arrival times, checked on hand-built conflicts and through ``env.step``.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium
import numpy as np
import pytest
from highway_env.road.road import Road, RoadNetwork
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.controller import ControlledVehicle
from highway_env.vehicle.kinematics import Vehicle

import chicken_traffic  # noqa: F401  registers the environment
from chicken_traffic.highway.games import CrosswalkGames
from chicken_traffic.highway.pedestrian import Pedestrian
from chicken_traffic.highway.vehicles import ChickenIDMVehicle, commanded_speed

LANE0, LANE1 = ("0", "1", 0), ("0", "1", 1)
"""highway-env's straight road: lane 0 at y = 0, lane 1 at y = 4."""


def road(lanes: int = 2) -> Road:
    return Road(RoadNetwork.straight_road_network(lanes, speed_limit=30.0), np_random=np.random.RandomState(0))


def scene(vehicle_class: type, target_speed: float, leaders: tuple[tuple[int, float, float], ...] = (), speed: float = 5.0, **kwargs: Any) -> Any:
    """A vehicle at x = 100 in lane 0 (at 5 m/s unless told), and IDM leaders (lane, gap ahead, speed)."""
    r = road()
    vehicle = vehicle_class(r, [100.0, 0.0], speed=speed, target_speed=target_speed, **kwargs)
    r.vehicles.append(vehicle)
    for lane, gap, speed in leaders:
        r.vehicles.append(IDMVehicle(r, [100.0 + gap, 4.0 * lane], speed=speed))
    return vehicle


LEADERLESS, LEADER, CHANGING = (), ((0, 20.0, 3.0),), ((1, 20.0, 3.0),)


@pytest.mark.parametrize("multiplier", [0.5, 0.45, 0.0])
@pytest.mark.parametrize("leaders, target_lane", [(LEADERLESS, LANE0), (LEADER, LANE0), (CHANGING, LANE1)],
                         ids=["free road", "leader in lane", "changing lanes towards a leader"])
def test_slow_is_highway_envs_idm_towards_the_modulated_target(multiplier: float, leaders: tuple, target_lane: tuple) -> None:
    """SLOW's acceleration equals highway-env's IDMVehicle's with target ``multiplier * 12`` in the
    same scene: the leader counts (its interaction term), and while changing lanes the target
    lane's leader counts too (IDM's min over both lanes). The commanded target itself is kept."""
    chicken = scene(ChickenIDMVehicle, 12.0, leaders, target_lane_index=target_lane)
    chicken.speed_multiplier = multiplier
    reference = scene(IDMVehicle, 12.0, leaders, target_lane_index=target_lane)
    reference.target_speed = 12.0 * multiplier  # after construction: highway-env reads a 0 target as "the current speed"
    chicken.act()
    reference.act()
    assert chicken.action["acceleration"] == pytest.approx(reference.action["acceleration"], abs=1e-12)
    assert chicken.action["steering"] == pytest.approx(reference.action["steering"], abs=1e-12)
    assert chicken.target_speed == 12.0


def test_slow_behind_a_leader_brakes_harder_than_slow_alone_and_than_plain_idm() -> None:
    """Why the leader matters: at 5 m/s towards 0.5 * 12 = 6 m/s the leader 20 m ahead at 3 m/s
    adds braking on top of the lower target; the free road's SLOW accelerates (3 * (1 - (5/6)^4) =
    1.55 m/s^2) and plain IDM behind the leader brakes less."""
    def acceleration(leaders: tuple, multiplier: float) -> float:
        vehicle = scene(ChickenIDMVehicle, 12.0, leaders)
        vehicle.speed_multiplier = multiplier
        vehicle.act()
        return float(vehicle.action["acceleration"])

    behind = acceleration(LEADER, 0.5)
    assert behind < acceleration(LEADERLESS, 0.5) - 0.5 and behind < acceleration(LEADER, 1.0) - 0.5


def test_a_nan_multiplier_stops_exactly_as_multiplier_zero() -> None:
    """Documented (``safe_multiplier``): NaN is not one number, so 0: the vehicle brakes as one told
    to stand, frame by frame for 3 s, and not as plain IDM (which at its target speed holds it)."""
    nan, zero = scene(ChickenIDMVehicle, 10.0), scene(ChickenIDMVehicle, 10.0)
    nan.speed_multiplier, zero.speed_multiplier = math.nan, 0.0
    assert nan.speed_multiplier == 0.0
    for _ in range(45):
        for vehicle in (nan, zero):
            vehicle.act()
        assert nan.action["acceleration"] == zero.action["acceleration"]
        for vehicle in (nan, zero):
            vehicle.step(1 / 15)
    assert nan.speed == zero.speed < 1.0


def test_defaults_stand_still_keep_full_speed_and_lane() -> None:
    """A vehicle built with no speed stands (0 m/s); its multiplier starts at 1.0 (FAST), so its own
    command is its target speed; lane changes are off by default."""
    vehicle = ChickenIDMVehicle(road(), [100.0, 0.0], target_speed=8.0)
    assert vehicle.speed == 0.0 and vehicle.speed_multiplier == 1.0 and vehicle.enable_lane_change is False
    assert commanded_speed(vehicle, 1.0) == (8.0, 8.0)


def test_every_constructor_argument_reaches_highway_envs_vehicle() -> None:
    """Heading, speed, target lane, target speed, route, lane changes and MOBIL's timer as given."""
    route = [("0", "1", 1)]
    vehicle = ChickenIDMVehicle(road(), [100.0, 0.0], heading=0.1, speed=5.0, target_lane_index=LANE1, target_speed=7.0,
                                route=route, enable_lane_change=True, timer=0.3)
    assert (vehicle.heading, vehicle.speed, vehicle.target_lane_index, vehicle.target_speed) == (0.1, 5.0, LANE1, 7.0)
    assert vehicle.route == route and vehicle.enable_lane_change is True and vehicle.timer == 0.3


def lane_after(vehicle_class: type, seconds: float = 6.0, **kwargs: Any) -> int:
    """The lane of a vehicle made as the env makes traffic (``make_on_lane``) 20 m behind a 2 m/s
    leader in lane 0, lane 1 free, after ``seconds`` of highway-env's IDM/MOBIL at 15 Hz."""
    r = road()
    vehicle = vehicle_class.make_on_lane(r, LANE0, 100.0, speed=10.0)
    for name, value in kwargs.items():
        setattr(vehicle, name, value)
    r.vehicles += [vehicle, IDMVehicle.make_on_lane(r, LANE0, 120.0, speed=2.0)]
    for _ in range(int(seconds * 15)):
        r.act()
        r.step(1 / 15)
    return vehicle.lane_index[2]


def test_traffic_keeps_its_lane_through_the_crosswalk_unless_told_otherwise() -> None:
    """Made as the env makes its traffic, a ChickenIDMVehicle stays behind the slow leader in its
    lane; the same scene makes MOBIL overtake (IDMVehicle with lane changes on), so the scene does
    ask for a lane change."""
    assert lane_after(ChickenIDMVehicle) == 0
    assert lane_after(IDMVehicle, enable_lane_change=True) == 1


def test_a_crashed_vehicle_acts_as_highway_envs_crashed_idm() -> None:
    """highway-env's IDM leaves a crashed vehicle's action alone (the physics then brakes it):
    a SLOW ChickenIDMVehicle does the same rather than computing a new acceleration."""
    vehicles = scene(ChickenIDMVehicle, 12.0, LEADER), scene(IDMVehicle, 12.0, LEADER)
    for vehicle in vehicles:
        vehicle.crashed, vehicle.action = True, {"acceleration": 1.5, "steering": 0.0}
    vehicles[0].speed_multiplier = 0.5
    for vehicle in vehicles:
        vehicle.act()
    assert vehicles[0].action == vehicles[1].action == {"acceleration": 1.5, "steering": 0.0}


@pytest.mark.parametrize("multiplier, expected", [(1.0, 10.0), (0.5, 5.0), (0.3, 3.0)])
def test_a_chicken_vehicles_command_is_its_modulated_target(multiplier: float, expected: float) -> None:
    """(target * multiplier, target): what the envelope caps, and the speed the game modulates."""
    vehicle = scene(ChickenIDMVehicle, 10.0)
    vehicle.speed_multiplier = multiplier
    assert commanded_speed(vehicle, 1.0) == pytest.approx((expected, 10.0))


def test_a_speed_controlled_vehicles_command_is_its_target() -> None:
    """Any other ControlledVehicle (highway-env's IDM, the MDP ego): its target speed, twice."""
    assert commanded_speed(scene(ControlledVehicle, 12.0), 1.0) == (12.0, 12.0)
    assert commanded_speed(scene(IDMVehicle, 7.0), 1.0) == (7.0, 7.0)


@pytest.mark.parametrize("acceleration, period, expected", [(-2.0, 1.0, 3.0), (1.0, 0.5, 5.5), (-5.0, 1.0, 0.0), (-10.0, 1.0, 0.0)])
def test_an_acceleration_driven_vehicles_command_is_the_speed_it_reaches(acceleration: float, period: float, expected: float) -> None:
    """ContinuousAction's vehicle at 5 m/s: 5 + a * period, never below 0 (5 - 10 is 0, not -5)."""
    vehicle = Vehicle(road(), [100.0, 0.0], speed=5.0)
    vehicle.action = {"acceleration": acceleration, "steering": 0.0}
    assert commanded_speed(vehicle, period) == pytest.approx((expected, expected))


# -- the ego's most urgent game inside play: fewest game boxes, then the closest arrival times

SETTINGS = {"vehicle_u_crash": 100.0, "pedestrian_u_crash": 3.0, "vehicle_fast_speed": 10.0, "pedestrian_fast_speed": 1.4,
            "vehicle_box": 5.0, "pedestrian_box": 0.7, "pass_time": 1.29}


def ego_game(vehicle_distance: float, pedestrian_distances: list[float]) -> Any:
    """The ego's (vehicle 0's) observed decision with the pedestrians in this order."""
    games = CrosswalkGames(seed=0, **SETTINGS)
    count = len(pedestrian_distances)
    return games.play(np.full((1, count), vehicle_distance), np.array([pedestrian_distances]), ego_index=0).ego


@pytest.mark.parametrize("order", [(3.1, 4.45), (4.45, 3.1)])
def test_the_fewest_game_boxes_decide_even_against_a_closer_arrival_time(order: tuple[float, float]) -> None:
    """Ego 32.5 m out: 6 boxes of 5 m, 3.25 s. A at 3.1 m: 4 boxes of 0.7 m, 2.21 s, gap 1.04 s;
    B at 4.45 m: 6 boxes, 3.18 s, gap 0.07 s. Both are games (gap < 1.29 s); A's has
    max(min(6, 4), 2) = 4 boxes, B's 6: A is the most urgent, though B's times are closer."""
    ego = ego_game(32.5, list(order))
    assert ego.interesting and ego.pedestrian_distance == 3.1 and ego.game_boxes == 4


@pytest.mark.parametrize("order", [(3.3, 4.6), (4.6, 3.3)])
def test_equal_game_boxes_the_closest_arrival_times_decide(order: tuple[float, float]) -> None:
    """Ego 22.5 m out: 4 boxes, 2.25 s. A at 3.3 m: 4 boxes, 2.36 s, gap 0.11 s; B at 4.6 m: 6 boxes,
    3.29 s, gap 1.04 s. Both games have min(4, .) = 4 boxes: A's smaller gap decides."""
    ego = ego_game(22.5, list(order))
    assert ego.interesting and ego.pedestrian_distance == 3.3 and ego.game_boxes == 4


@pytest.mark.parametrize("order", [(1.4, 2.1), (2.1, 1.4)])
def test_without_a_game_the_ego_sees_the_conflict_closest_in_time(order: tuple[float, float]) -> None:
    """Ego 50 m out (5 s): A 1.4 m (1 s, gap 4 s), B 2.1 m (1.5 s, gap 3.5 s): neither within 1.29 s;
    the observed conflict is B's, the smaller gap."""
    ego = ego_game(50.0, list(order))
    assert not ego.interesting and ego.pedestrian_distance == 2.1


PEDESTRIAN_SPEED = 0.1
"""Slow walkers (0.05 m boxes) so that one 1 s step moves them a known 0.1 m."""


@pytest.mark.parametrize("first", ["urgent", "other"])
@pytest.mark.parametrize("ego_distance, boxes_decide", [(42.5, True), (32.5, False)])
def test_env_step_observes_the_most_urgent_of_two_pedestrians(first: str, ego_distance: float, boxes_decide: bool) -> None:
    """Through ``env.step``: after one FAST step (10 m/s, 1 s) the ego is ``ego_distance - 10`` m
    from both pedestrians' crossing point; pedestrian U walked from 0.32 to 0.22 m before the lane
    centre (4 boxes of 0.05 m, 2.2 s), O from 0.43 to 0.33 m (6 boxes, 3.3 s); pass time 2 s.

    - 32.5 m (6 boxes, 3.25 s): U's game has 4 boxes (gap 1.05 s), O's 6 (gap 0.05 s): U's, by boxes;
    - 22.5 m (4 boxes, 2.25 s): both games 4 boxes; U's gap 0.05 s, O's 1.05 s: U's, by time.
    Either pedestrian first in the road's list."""
    env = gymnasium.make("chicken_traffic/Crosswalk-v0", config={
        "pedestrians_count": 0, "pedestrian_rate": 0.0, "vehicles_count": 0, "lanes_count": 1, "safety": "none",
        "ego_distance": [ego_distance, ego_distance], "pedestrian_fast_speed": PEDESTRIAN_SPEED, "pass_time": 2.0}).unwrapped
    env.reset(seed=0)
    crosswalk = env.road.crosswalk
    lane_y = crosswalk.lane_centres[0]
    before = {"urgent": 0.32, "other": 0.43}
    for name in (first, "other" if first == "urgent" else "urgent"):  # walking +y, before the lane centre
        env.road.objects.append(Pedestrian(env.road, [crosswalk.x, lane_y - before[name]], heading=np.pi / 2, fast_speed=PEDESTRIAN_SPEED))
    _, _, _, _, info = env.step(0)
    assert crosswalk.x - env.vehicle.position[0] == pytest.approx(ego_distance - 10.0, abs=0.01)
    game = info["game"]
    assert game["interesting"] and game["pedestrian_distance"] == pytest.approx(0.22, abs=1e-6)
    assert game["game_boxes"] == 4 and game["vehicle_boxes"] == (6 if boxes_decide else 4)
    env.close()
