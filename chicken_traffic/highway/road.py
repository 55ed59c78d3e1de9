"""The straight road with a crosswalk: highway-env's RoadNetwork, StraightLane and Road.

Lanes run along +x from ``x = 0`` (lane ``i`` centred at ``y = i * lane_width``); the crosswalk
runs across them along y at ``x = crosswalk_x``. Pedestrians are road objects
(:class:`~chicken_traffic.highway.pedestrian.Pedestrian`) in ``road.objects``, so highway-env's
collision checks, kinematics observation, IDM front-object search and graphics all see them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from highway_env.road.lane import LineType, StraightLane
from highway_env.road.road import Road, RoadNetwork

from chicken_traffic.highway.pedestrian import Pedestrian

if TYPE_CHECKING:  # the envelope module imports this one
    from chicken_traffic.highway.envelope import RoadEnvelope

CROSSWALK_NODES = ("crosswalk-start", "crosswalk-end")


@dataclass(frozen=True)
class Crosswalk:
    """Where the crosswalk is: its centre line ``x``, its ``width`` and the lanes it crosses."""

    x: float
    width: float
    lane_centres: np.ndarray
    """y of every lane's centre line, lane index order."""
    lane_width: float

    @property
    def road_edges(self) -> tuple[float, float]:
        """y of the two kerbs."""
        return float(self.lane_centres[0] - self.lane_width / 2), float(self.lane_centres[-1] + self.lane_width / 2)


class CrosswalkLane(StraightLane):
    """The crosswalk as a lane across the road, so highway-env's lane graphics draw its two edges.

    It is nobody's lane: its weighted distance is infinite, so ``get_closest_lane_index`` never
    assigns a vehicle (or pedestrian) to it and no route leads onto it.
    """

    def distance_with_heading(self, position: np.ndarray, heading: float | None, heading_weight: float = 1.0) -> float:
        return np.inf


def crosswalk_network(lanes: int, length: float, speed_limit: float, crosswalk_x: float, crosswalk_width: float) -> tuple[RoadNetwork, Crosswalk]:
    """highway-env's straight road of ``lanes`` lanes plus the crosswalk lane across it at ``crosswalk_x``."""
    network = RoadNetwork.straight_road_network(lanes, start=0.0, length=length, speed_limit=speed_limit)
    width = StraightLane.DEFAULT_WIDTH
    crosswalk = Crosswalk(crosswalk_x, crosswalk_width, np.arange(lanes) * width, width)
    low, high = crosswalk.road_edges
    network.add_lane(*CROSSWALK_NODES, CrosswalkLane([crosswalk_x, low], [crosswalk_x, high], width=crosswalk_width,
                                                     line_types=(LineType.CONTINUOUS_LINE, LineType.CONTINUOUS_LINE), speed_limit=0.0))
    return network, crosswalk


class CrosswalkRoad(Road):
    """A highway-env Road whose pedestrians walk (they step before the collision checks) and whose
    vehicles drive under the safety envelope (:mod:`chicken_traffic.highway.envelope`)."""

    def __init__(self, network: RoadNetwork, crosswalk: Crosswalk, envelope: RoadEnvelope, **kwargs) -> None:
        super().__init__(network, **kwargs)
        self.crosswalk = crosswalk
        self.envelope = envelope

    @property
    def pedestrians(self) -> list[Pedestrian]:
        return [o for o in self.objects if isinstance(o, Pedestrian)]

    def neighbour_vehicles(self, vehicle: Any, lane_index: tuple | None = None) -> tuple[Any, Any]:
        """highway-env's vehicles (and objects) ahead of and behind ``vehicle``; under the envelope
        without the pedestrians, which the envelope alone answers for (highway-env's IDM would
        otherwise brake for a pedestrian up to 1 m beyond its lane's edge as if it stood in the lane,
        and so stop on the crosswalk it had committed to clear)."""
        if not self.envelope.settings.enforce:
            return super().neighbour_vehicles(vehicle, lane_index)
        objects = self.objects
        self.objects = [o for o in objects if not isinstance(o, Pedestrian)]
        try:
            return super().neighbour_vehicles(vehicle, lane_index)
        finally:
            self.objects = objects

    def act(self) -> None:
        """On a decision's first frame the envelope decides (on the positions the game saw, the ego's
        new action set), then every vehicle acts."""
        if self.envelope.due:
            self.envelope.decide(self.vehicles, self.pedestrians, self.crosswalk)
        super().act()

    def step(self, dt: float) -> None:
        """Move pedestrians, then vehicles within the envelope's limits, then check every vehicle
        against vehicles and objects; then record which vehicle touched which pedestrian."""
        pedestrians = self.pedestrians
        for pedestrian in pedestrians:
            pedestrian.step(dt)
        with self.envelope.limiting(dt):
            super().step(dt)
        self.envelope.record_contacts(self.vehicles, pedestrians, dt)
