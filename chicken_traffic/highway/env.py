"""``chicken_traffic/Crosswalk-v0``: a highway-env environment with a crosswalk and Chicken agents.

Scene: highway-env's straight road (``lanes_count`` lanes along +x) with a crosswalk across it at
``crosswalk_x``. The ego drives in ``ego_lane``, starting ``ego_distance`` metres before the
crosswalk at ``vehicle_fast_speed``; IDM vehicles (:class:`ChickenIDMVehicle`, lanes kept) drive
in the other lanes and behind the ego; pedestrians (:class:`Pedestrian`) cross.

Time: one step = one decision period = one tick of the game (``1 / policy_frequency`` s).
Boxes default to half of what each agent covers in a tick at FAST, so FAST = 2 boxes a tick and
SLOW = 1, as in the game: vehicle 10 m/s -> 5 m boxes, pedestrian 1.4 m/s -> 0.7 m boxes at 1 Hz.

Safety (``"safety"``): ``"envelope"`` (default) runs the safety envelope beneath the game on every
vehicle, the IDM traffic and the ego alike (a shield for learning agents: whatever the action, the
ego's acceleration is limited so that it keeps the option to stop; see
:mod:`chicken_traffic.highway.envelope`); ``"none"`` is the paper's pure model, the envelope only
judging who was at fault in a contact.

Reward (the game's own utilities, for the ego = player X): ``-u_time`` for each step that starts
with the ego still before the far edge of the crosswalk, ``-vehicle_u_crash`` on the step the
ego crashes (into a pedestrian or a vehicle). Terminated: the ego crashed or has passed the
crosswalk; truncated: ``duration`` seconds.
"""

from __future__ import annotations

import math
from functools import partial
from typing import Any

import numpy as np
from highway_env import utils
from highway_env.envs.common.abstract import AbstractEnv
from highway_env.envs.common.action import action_factory
from highway_env.envs.common.graphics import EnvViewer
from highway_env.envs.common.observation import observation_factory
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.graphics import VehicleGraphics
from highway_env.vehicle.kinematics import Vehicle

from chicken_traffic.controller import BELIEFS, PASS_TIME_LIMIT, VELOCITY_LIMIT
from chicken_traffic.errors import ChickenInputError
from chicken_traffic.penalties import draw_penalty, is_distribution, parse_penalty, typical
from chicken_traffic.highway.action import ChickenAction
from chicken_traffic.highway.envelope import SAFETY_MODES, RoadEnvelope, settings_from_config
from chicken_traffic.highway.games import CrosswalkGames, Games, conflict_distances, game_state
from chicken_traffic.highway.observation import ChickenObservation
from chicken_traffic.highway.pedestrian import Pedestrian
from chicken_traffic.highway.road import CrosswalkRoad, crosswalk_network
from chicken_traffic.highway.vehicles import ChickenIDMVehicle
from chicken_traffic.safety import ASSUMPTIONS
from chicken_traffic.settings import COORDINATE_LIMIT, checked_choice, checked_integer, checked_keys, checked_number, checked_pair
from chicken_traffic.settings import pass_time as resolved_pass_time
from chicken_traffic.solver import VALUE_LIMIT

ROAD_NODES = ("0", "1")
KIND = "highway env"


def _box(config: dict, agent: str) -> float:
    """The agent's box in metres: configured, else half its FAST distance in one decision period."""
    configured = config[f"{agent}_box"]
    return configured if configured is not None else config[f"{agent}_fast_speed"] / (2 * config["policy_frequency"])


def pass_time(config: dict) -> float:
    """Seconds (:func:`chicken_traffic.settings.pass_time`): configured, "boxes" or, by default (None here),
    "bodies": how far apart in time the two centres can reach the conflict point and still touch at FAST:
    half the time the vehicle's body (plus the pedestrian's) takes to pass the pedestrian's path, plus half
    the time the pedestrian takes to cross the vehicle's width.

    The core's box default (one box at FAST, 0.5 s here) suits the pod, whose body is about a box;
    a car is 5 m x 2 m, and the pedestrian needs 2 s to walk across it: 1.29 s with the defaults.
    """
    speeds = config["vehicle_fast_speed"], config["pedestrian_fast_speed"]
    return resolved_pass_time("bodies" if config["pass_time"] is None else config["pass_time"],
                              boxes=(_box(config, "vehicle"), speeds[0], _box(config, "pedestrian"), speeds[1]),
                              bodies=(Vehicle.LENGTH, Vehicle.WIDTH, Pedestrian.LENGTH, *speeds), high=PASS_TIME_LIMIT, kind=KIND)


def controller_settings(config: dict) -> dict[str, Any]:
    """The core controller's settings (ControllerConfig keywords) that this configuration implies."""
    return {
        **{name: typical(parse_penalty(name, config[name])) for name in ("vehicle_u_crash", "pedestrian_u_crash")},
        "beliefs": config["beliefs"], "u_time": config["u_time"],
        "vehicle_fast_speed": config["vehicle_fast_speed"], "pedestrian_fast_speed": config["pedestrian_fast_speed"],
        "vehicle_box": _box(config, "vehicle"), "pedestrian_box": _box(config, "pedestrian"),
        "pass_time": pass_time(config), "slow_multiplier": config["slow_multiplier"], "max_boxes": config["max_boxes"],
    }


def check_config(config: dict) -> None:
    """Raise ChickenInputError naming the first scene setting that is unknown or out of range (the game's
    own settings are checked by the controller)."""
    checked_keys(config, CrosswalkEnv.default_config(), KIND, open_sections=("observation", "action"))
    number = partial(checked_number, kind=KIND)
    checked_integer("lanes_count", config["lanes_count"], 1, 1000, kind=KIND)
    checked_integer("ego_lane", config["ego_lane"], 0, config["lanes_count"] - 1, kind=KIND)
    for name in ("pedestrians_count", "vehicles_count"):
        checked_integer(name, config[name], 0, 100000, kind=KIND)
    for name in ("vehicle_fast_speed", "pedestrian_fast_speed"):
        number(name, config[name], 0.0, VELOCITY_LIMIT, unit="m/s")
    for name in ("road_length", "crosswalk_width"):
        number(name, config[name], 0.0, COORDINATE_LIMIT, unit="m")
    number("duration", config["duration"], 0.0, COORDINATE_LIMIT, unit="s")
    for name in ("vehicles_density", "policy_frequency", "simulation_frequency"):
        number(name, config[name], 0.0, VALUE_LIMIT, unit="Hz" if name.endswith("frequency") else "")
    number("pedestrian_rate", config["pedestrian_rate"], 0.0, VALUE_LIMIT, low_inclusive=True, unit="1/s")
    number("pedestrian_arrival_spread", config["pedestrian_arrival_spread"], 0.0, COORDINATE_LIMIT, low_inclusive=True, unit="s")
    before = math.nextafter(config["road_length"], 0.0)  # the crosswalk lies inside the road
    number("crosswalk_x", config["crosswalk_x"], 0.0, before, unit="m")
    checked_pair("ego_distance", config["ego_distance"], 0.0, math.nextafter(config["crosswalk_x"], 0.0), low_inclusive=True, unit="m",
                 kind=KIND)
    checked_pair("pedestrian_kerb_distance", config["pedestrian_kerb_distance"], 0.0, COORDINATE_LIMIT, low_inclusive=True, unit="m", kind=KIND)
    checked_choice("beliefs", config["beliefs"], BELIEFS, kind=KIND)
    for name in ("vehicle_u_crash", "pedestrian_u_crash"):
        if is_distribution(parse_penalty(f"{KIND} setting {name!r}", config[name])) and config["beliefs"] != "own":
            raise ChickenInputError(f"{KIND} setting 'beliefs' must be 'own' where {name} is a distribution (each agent plays its own game), "
                                    f"got {config['beliefs']!r}")
    checked_choice("safety", config["safety"], SAFETY_MODES, kind=KIND)
    checked_choice("envelope_assumption", config["envelope_assumption"], ASSUMPTIONS, kind=KIND)
    number("vehicle_decel_mps2", config["vehicle_decel_mps2"], 0.0, VELOCITY_LIMIT, unit="m/s^2")
    number("vehicle_emergency_decel_mps2", config["vehicle_emergency_decel_mps2"], config["vehicle_decel_mps2"], VELOCITY_LIMIT,
           low_inclusive=True, unit="m/s^2 (at least vehicle_decel_mps2)")
    number("envelope_stop_margin_m", config["envelope_stop_margin_m"], 0.0, COORDINATE_LIMIT, low_inclusive=True, unit="m")
    number("envelope_reaction_s", config["envelope_reaction_s"], 0.0, COORDINATE_LIMIT, low_inclusive=True, unit="s (None: one decision period)",
           optional=True)
    pass_time(config)


class CrosswalkEnv(AbstractEnv):
    """A crosswalk on a straight road; the agent drives the ego through it (see the module doc).

    Spaces (defaults): action ``Discrete(2)``, 0 = FAST, 1 = SLOW (:class:`ChickenAction`), or any
    highway-env action type via ``config["action"]``; observation ``Dict(kinematics, game)``
    (:class:`ChickenObservation`), or any highway-env observation type via ``config["observation"]``
    (the game state is then in ``info["game"]`` only).
    """

    @classmethod
    def default_config(cls) -> dict:
        config = super().default_config()
        config.update({
            "observation": {"type": "ChickenKinematics", "vehicles_count": 8, "features": ["presence", "x", "y", "vx", "vy"]},
            "action": {"type": "ChickenAction"},
            "simulation_frequency": 15,  # [Hz]
            "policy_frequency": 1,  # [Hz]: one decision period = one tick of the game
            "duration": 30,  # [s]
            "other_vehicles_type": "chicken_traffic.highway.vehicles.ChickenIDMVehicle",
            # scene
            "lanes_count": 2, "road_length": 400.0, "crosswalk_x": 200.0, "crosswalk_width": 4.0,
            "ego_lane": 0, "ego_distance": [50.0, 90.0],  # [m] before the crosswalk
            "vehicles_count": 4, "vehicles_density": 1.0,
            "pedestrians_count": 1,  # at reset, timed to meet the ego
            "pedestrian_arrival_spread": 1.5,  # [s] they reach the ego's lane within +- this of the ego (at FAST)
            "pedestrian_rate": 0.1,  # [1/s] more pedestrians arriving at the kerbs during the episode
            "pedestrian_kerb_distance": [0.5, 3.0],  # [m] where arriving pedestrians start, beyond the kerb
            # the game
            "vehicle_fast_speed": 10.0, "pedestrian_fast_speed": 1.4,  # [m/s]
            "vehicle_box": None, "pedestrian_box": None,  # [m]; None: fast_speed / (2 * policy_frequency)
            "pass_time": None,  # [s], "boxes" or "bodies"; None: "bodies", see pass_time()
            "slow_multiplier": 0.5, "max_boxes": 2000,
            "vehicle_u_crash": 100.0,  # [s] the vehicles' (and the ego's) crash penalty: the pod's
            "pedestrian_u_crash": 3.0,  # [s] the pedestrians' penalty: the paper's fit
            "beliefs": "own",  # each plays the symmetric game with its own penalty; "shared": both known
            "u_time": 1.0,  # cost of a tick
            # the safety envelope beneath the game (chicken_traffic.highway.envelope)
            "safety": "envelope",  # "none": the paper's pure model
            "vehicle_decel_mps2": -IDMVehicle.COMFORT_ACC_MIN,  # [m/s2] 5: comfortable braking, highway-env's IDM
            "vehicle_emergency_decel_mps2": IDMVehicle.ACC_MAX,  # [m/s2] 6: the hardest highway-env's IDM brakes
            "envelope_reaction_s": None,  # [s] None: one decision period
            "envelope_stop_margin_m": 1.0,  # [m] kept before the crosswalk
            "envelope_assumption": "walking",  # or "worst-case" (RSS-like), see chicken_traffic.safety
            # rendering
            "screen_width": 900, "screen_height": 260, "scaling": 6.5, "centering_position": [0.25, 0.5],
        })
        return config

    def define_spaces(self) -> None:
        """highway-env's observation and action types, plus this package's two defaults."""
        observation, action = self.config["observation"], self.config["action"]
        if observation["type"] == "ChickenKinematics":
            self.observation_type = ChickenObservation(self, max_boxes=self.config["max_boxes"], **observation)
        else:
            self.observation_type = observation_factory(self, observation)
        if action["type"] == "ChickenAction":
            self.action_type = ChickenAction(self, **{"fast_speed": self.config["vehicle_fast_speed"], "slow_multiplier": self.config["slow_multiplier"], **action})
        else:
            self.action_type = action_factory(self, action)
        self.observation_space = self.observation_type.space()
        self.action_space = self.action_type.space()

    # --- scene -------------------------------------------------------------------------------

    def _reset(self) -> None:
        check_config(self.config)
        cfg = self.config
        network, crosswalk = crosswalk_network(cfg["lanes_count"], cfg["road_length"], cfg["vehicle_fast_speed"], cfg["crosswalk_x"], cfg["crosswalk_width"])
        self.road = CrosswalkRoad(network, crosswalk, RoadEnvelope(settings_from_config(cfg)), np_random=self.np_random,
                                  record_history=cfg["show_trajectories"])
        game_seed = int(self.np_random.integers(2**62))
        self.chicken = CrosswalkGames(seed=game_seed, **controller_settings(cfg))
        self._penalties = {"vehicle": (parse_penalty("vehicle_u_crash", cfg["vehicle_u_crash"]), {}),
                           "pedestrian": (parse_penalty("pedestrian_u_crash", cfg["pedestrian_u_crash"]), {})}
        self._penalty_seed = game_seed % 2**32
        self._step_rewards = {"time": 0.0, "crash": 0.0}
        self._create_ego()
        self._create_traffic()
        for _ in range(cfg["pedestrians_count"]):
            self._spawn_pedestrian(meet_ego=True)
        self._update_games()

    def _lane(self, index: int):
        return self.road.network.get_lane((*ROAD_NODES, index))

    def _create_ego(self) -> None:
        cfg = self.config
        self.ego_start_x = cfg["crosswalk_x"] - self.np_random.uniform(*cfg["ego_distance"])
        lane = self._lane(cfg["ego_lane"])
        ego = self.action_type.vehicle_class(self.road, lane.position(self.ego_start_x, 0), lane.heading_at(0), cfg["vehicle_fast_speed"])
        ego.color = VehicleGraphics.EGO_COLOR  # green, as highway-env draws its MDP egos
        self.controlled_vehicles = [ego]
        self.road.vehicles.append(ego)

    def _create_traffic(self) -> None:
        """``vehicles_count`` IDM vehicles before the crosswalk, at least ``(12 m + speed) / density``
        apart in a lane (highway-env's spacing), in the ego's lane only behind it."""
        cfg, rng = self.config, self.np_random
        vehicle_class = utils.class_from_path(cfg["other_vehicles_type"])
        speed = cfg["vehicle_fast_speed"]
        spacing = (12.0 + speed) / cfg["vehicles_density"]
        placed = [(cfg["ego_lane"], self.ego_start_x)]
        for _ in range(cfg["vehicles_count"]):
            for _attempt in range(20):
                lane, x = int(rng.integers(cfg["lanes_count"])), rng.uniform(max(0.0, cfg["crosswalk_x"] - 160.0), cfg["crosswalk_x"] - 10.0)
                clear_of_ego = lane != cfg["ego_lane"] or x < self.ego_start_x
                if clear_of_ego and all(lane != other or abs(x - other_x) >= spacing for other, other_x in placed):
                    placed.append((lane, x))
                    self.road.vehicles.append(vehicle_class.make_on_lane(self.road, (*ROAD_NODES, lane), x, speed=speed))
                    break

    def _spawn_pedestrian(self, meet_ego: bool = False) -> None:
        """A pedestrian on the crosswalk beyond one kerb, walking across. ``meet_ego``: placed to reach
        the ego's lane within ``pedestrian_arrival_spread`` s of the ego (never inside the road)."""
        cfg, rng, crosswalk = self.config, self.np_random, self.road.crosswalk
        sign = 1.0 if rng.random() < 0.5 else -1.0
        half = (crosswalk.width - Pedestrian.WIDTH) / 2
        x = crosswalk.x + rng.uniform(-half, half)
        low, high = crosswalk.road_edges
        kerb = low if sign > 0 else high
        nearest, farthest = cfg["pedestrian_kerb_distance"]
        if meet_ego:
            ego_time = (x - self.vehicle.position[0]) / cfg["vehicle_fast_speed"]
            arrival = max(ego_time + rng.uniform(-1, 1) * cfg["pedestrian_arrival_spread"], 0.0)
            y = crosswalk.lane_centres[cfg["ego_lane"]] - sign * arrival * cfg["pedestrian_fast_speed"]
            y = min(y, kerb - nearest) if sign > 0 else max(y, kerb + nearest)
        else:
            y = kerb - sign * rng.uniform(nearest, farthest)
        self.road.objects.append(Pedestrian(self.road, [x, y], heading=sign * np.pi / 2, fast_speed=cfg["pedestrian_fast_speed"]))

    def _update_pedestrians(self) -> None:
        """Remove pedestrians 1 m past the far kerb; add the ones that arrived (Poisson, ``pedestrian_rate``)."""
        low, high = self.road.crosswalk.road_edges
        self.road.objects = [o for o in self.road.objects
                             if not isinstance(o, Pedestrian) or (o.position[1] - (high if o.walking_sign > 0 else low)) * o.walking_sign < 1.0]
        for _ in range(self.np_random.poisson(self.config["pedestrian_rate"] / self.config["policy_frequency"])):
            self._spawn_pedestrian()

    # --- the game ----------------------------------------------------------------------------

    def _update_games(self) -> None:
        """Every agent's Chicken decision for the next period, from the current positions."""
        vehicles = [v for v in self.road.vehicles if not v.crashed]
        pedestrians = [p for p in self.road.pedestrians if not p.crashed]
        lanes = self.road.crosswalk.lane_centres
        vehicle_distance, pedestrian_distance = conflict_distances(
            np.array([v.position[0] for v in vehicles]), np.array([lanes[v.lane_index[2]] for v in vehicles]),
            np.array([p.position for p in pedestrians]).reshape(-1, 2), np.array([p.walking_sign for p in pedestrians]))
        ego_index = vehicles.index(self.vehicle) if self.vehicle in vehicles else None
        self._decisions: Games = self.chicken.play(vehicle_distance, pedestrian_distance, ego_index,
                                                   self._own_penalties("vehicle", vehicles), self._own_penalties("pedestrian", pedestrians))
        self._players = (vehicles, pedestrians)

    def _own_penalties(self, role: str, agents: list) -> np.ndarray | None:
        """Each agent's own penalty where the config gives a distribution (drawn once, in order of
        first appearance, seeded by the episode); None where everybody has the config's number."""
        spec, drawn = self._penalties[role]
        if not is_distribution(spec):
            return None
        for agent in agents:
            if agent not in drawn:
                drawn[agent] = draw_penalty(spec, self._penalty_seed, role, f"{role}{len(drawn)}")
        return np.array([drawn[agent] for agent in agents])

    def ego_u_crash(self) -> float:
        """The ego's own crash penalty (s): the config's number, or its draw from the distribution."""
        own = self._own_penalties("vehicle", [self.vehicle])
        return float(self.config["vehicle_u_crash"]) if own is None else float(own[0])

    def _apply_games(self) -> None:
        """Set every agent's multiplier for the period; the envelope decides on its first frame."""
        self.road.envelope.due = True
        vehicles, pedestrians = self._players
        for vehicle, multiplier in zip(vehicles, self._decisions.vehicle_multipliers, strict=True):
            if isinstance(vehicle, ChickenIDMVehicle):
                vehicle.speed_multiplier = multiplier
        for pedestrian, multiplier in zip(pedestrians, self._decisions.pedestrian_multipliers, strict=True):
            pedestrian.speed_multiplier = multiplier

    def game_state(self) -> np.ndarray:
        """The ego's game-state vector (:data:`~chicken_traffic.highway.games.GAME_FEATURES`)."""
        return game_state(self._decisions.ego, self.config["max_boxes"])

    # --- stepping, reward, end ---------------------------------------------------------------

    def _simulate(self, action=None) -> None:
        in_game = not self.has_passed()
        self._apply_games()
        super()._simulate(action)
        self._step_rewards = {"time": -self.config["u_time"] if in_game else 0.0,
                              "crash": -self.ego_u_crash() if self.vehicle.crashed else 0.0}
        self._update_pedestrians()
        self._update_games()

    def has_passed(self) -> bool:
        """Whether the ego's rear is beyond the far edge of the crosswalk."""
        crosswalk = self.road.crosswalk
        return bool(self.vehicle.position[0] - self.vehicle.LENGTH / 2 > crosswalk.x + crosswalk.width / 2)

    def _rewards(self, action) -> dict[str, float]:
        return dict(self._step_rewards)

    def _reward(self, action) -> float:
        return float(sum(self._step_rewards.values()))

    def _is_terminated(self) -> bool:
        return bool(self.vehicle.crashed or self.has_passed())

    def _is_truncated(self) -> bool:
        return bool(self.time >= self.config["duration"])

    def _info(self, obs, action=None) -> dict:
        info = super()._info(obs, action)
        travelled = self.vehicle.position[0] - self.ego_start_x
        info.update({
            "passed": self.has_passed(),
            "delay": float(self.time - travelled / self.config["vehicle_fast_speed"]),  # [s] lost against FAST all the way
            "game": None if self._decisions.ego is None else self._decisions.ego.to_dict(),
            "pedestrians": len(self.road.pedestrians),
            "pedestrian_crashes": sum(p.crashed for p in self.road.pedestrians),
            "traffic_speed": self.traffic_speed(),
            "safety": self.config["safety"],
            **self.road.envelope.metrics(self.vehicle),
        })
        return info

    def traffic_speed(self) -> float:
        """Mean speed (m/s) of the vehicles other than the ego; NaN without any."""
        speeds = [v.speed for v in self.road.vehicles if v is not self.vehicle]
        return float(np.mean(speeds)) if speeds else math.nan

    def render(self) -> np.ndarray | None:
        """highway-env's rendering; offscreen frames are drawn even under ``SDL_VIDEODRIVER=dummy``
        (highway-env 1.12 disables drawing whenever that driver is set, giving black frames)."""
        if self.viewer is None and self.render_mode is not None:
            self.viewer = EnvViewer(self)
            self.viewer.enabled = self.viewer.enabled or self.viewer.offscreen
        return super().render()
