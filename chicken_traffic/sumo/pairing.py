"""Pairing: which vehicles and pedestrians head for the same conflict point, and how far each is.

A vehicle is paired with every pedestrian heading for a crossing that the vehicle's route crosses at
its next junction (``ConflictMap``), while both are within ``lookahead_s`` at FAST speed of the
conflict point. Vehicle distance is arc length along its lanes; pedestrian distance the straight
line to the conflict point, negative once a person on the crossing walks away from it.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import traci.constants as tc

from chicken_traffic.sumo.conflicts import Conflict, ConflictMap
from chicken_traffic.sumo import geometry as geometry_module
from chicken_traffic.sumo.geometry import CrossingPath, Polylines, band_extent, zone_extent
from chicken_traffic.sumo.nets import SOURCES_DIR
from chicken_traffic.sumo.scenario import Scenario

PAIR_COLUMNS = ["vehicle", "person", "crossing", "geometry", "path", "path_station", "vehicle_distance", "pedestrian_distance",
                "vehicle_speed", "vehicle_desired", "vehicle_xy", "vehicle_angle", "person_xy", "person_speed",
                "person_along", "person_across", "person_walk", "conflict_speed", "person_on_crossing", "person_to_kerb",
                "zone_before", "zone_after", "band_low", "band_high", "reach_low"]
"""``geometry``: the conflict's ``CrossingPath``; ``path``: its path's number in
``PairFinder.paths``, ``path_station``: the conflict point's arc length along it; ``person_along``: the person's offset along the
vehicle's path from the conflict point (m, positive ahead); ``person_across``: its place on the
crossing, the arc length from the conflict point in the direction it walks (negative before it);
``person_walk``: its speed in that direction (m/s); ``person_on_crossing``: its road is the crossing;
``person_to_kerb``: how far it is, in that direction, from the end of the crossing it steps on at
(negative once past it); ``conflict_speed``: the speed limit of the vehicle's lane at the conflict point; ``zone_before``,
``zone_after``: how far before and after the conflict point the vehicle's front is when its body
first and last touches the crossing (``geometry.zone_extent``: ``after`` includes the body's
length); ``band_low``, ``band_high``: the
stretch of the crossing the vehicle's body sweeps, in the person's coordinate (``geometry.band_extent``);
``reach_low``: where on the crossing's line, continued over the footway or corner before it, the
body itself first reaches (at most ``band_low``)."""
CORNER_M = 5.0
"""How far beyond a crossing's ends (over a corner's walking area) a body's reach is looked for."""
EXTENTS_DIR = SOURCES_DIR / "build" / "extents"
"""Where each net's measured extents are kept between runs: measuring them is most of a first run's
work on a city net (about 6 ms per path and crossing); the file is keyed by the net's bytes, the
bodies and margins, and this code, so that any change measures afresh."""
_EXTENTS_IN_MEMORY: dict[Path, dict[str, tuple[float, ...]]] = {}


@dataclass
class Vehicle:
    """What the runner keeps of a vehicle: its route (read once) and whether the policy drives it."""

    route: tuple[str, ...]
    controlled: bool


@dataclass
class Person:
    """What the runner keeps of a person: its walk and where along it it is."""

    edges: tuple[str, ...]
    index: int = 0
    where: tuple[str, str] = ("", "")
    """(road, next edge) of the last lookup, and its answer: people stay on an edge for many steps."""
    crossings: tuple[str, ...] = ()
    directions: dict[str, tuple[float, float]] = field(default_factory=dict)
    """crossing -> the unit vector in which it walks over it, from the end it was nearer at first sight."""



def _load_extents(path: Path) -> dict[str, tuple[float, ...]]:
    """A net's kept extents (none when the file is missing or unreadable: they are measured again)."""
    if path not in _EXTENTS_IN_MEMORY:
        try:
            _EXTENTS_IN_MEMORY[path] = {name: tuple(values) for name, values in json.loads(path.read_text()).items()}
        except (OSError, ValueError, AttributeError):
            return {}
    return _EXTENTS_IN_MEMORY[path]


class PairFinder:
    """Pairs of one net and scenario; people's next crossings are cached between steps."""

    def __init__(self, conflicts: ConflictMap, scenario: Scenario) -> None:
        self.conflicts, self.scenario = conflicts, scenario
        self._store = self._store_path() if scenario is not None and conflicts.digest else None
        self._extents: dict[str, tuple[float, ...]] = dict(_load_extents(self._store)) if self._store else {}
        self._measured = 0
        self._zones: dict[int, tuple[float, float]] = {}
        self.near_people: set[str] = set()
        """Vehicles of the last :meth:`pairs` with a crossing on their way, within the lookahead or just
        behind it, that has people near it (paired with them or not)."""
        self.paths = Polylines()
        """Every vehicle path met, numbered (the pairs' ``path`` column): where a body's back is."""

    def _store_path(self) -> Path:
        """The extents file of this net, bodies and margins, and code."""
        vehicles, pedestrians, settings = self.scenario["vehicles"], self.scenario["pedestrians"], self.scenario["envelope"]
        key = hashlib.sha256(json.dumps([self.conflicts.digest, vehicles["length_m"], vehicles["width_m"], pedestrians["width_m"],
                                         settings["band_margin_m"], settings["stop_margin_m"], CORNER_M]).encode())
        for module in (geometry_module.__file__, __file__):
            key.update(Path(module).read_bytes())
        return EXTENTS_DIR / f"{key.hexdigest()[:20]}.json"

    def save_extents(self) -> None:
        """Keep the extents measured in this run for the next (atomically; concurrent runs may race,
        the last one's complete file wins)."""
        if not self._store or not self._measured:
            return
        _EXTENTS_IN_MEMORY[self._store] = dict(self._extents)
        EXTENTS_DIR.mkdir(parents=True, exist_ok=True)
        partial = self._store.with_suffix(f".{os.getpid()}.tmp")
        partial.write_text(json.dumps({name: list(values) for name, values in {**_load_extents(self._store), **self._extents}.items()}))
        partial.replace(self._store)

    def _zone(self, geometry: CrossingPath) -> tuple[float, float]:
        """Arc lengths along the path where the vehicle's front is when its body first and last touches the crossing."""
        key = id(geometry)
        if key not in self._zones:
            vehicles = self.scenario["vehicles"]
            before, after = zone_extent(geometry, vehicles["length_m"], vehicles["width_m"] / 2, self.scenario["pedestrians"]["width_m"] / 2)
            self._zones[key] = (geometry.station - before, geometry.station + after)
        return self._zones[key]

    def extents(self, conflict: Conflict) -> tuple[float, ...]:
        """(zone before, zone after, band low, band high, reach low, reach high) of a conflict for this
        scenario's bodies, band and reach in the crossing's own direction; computed once per path and crossing.

        Zones of crossings on the same path that a car cannot stand between (its back would not have
        left one when its front stops ``envelope.stop_margin_m`` before the next) are one zone: a
        right or left turn through a tight junction either clears both crossings or waits before the first.
        """
        geometry = conflict.geometry
        key = geometry.name or str(id(geometry))
        if key not in self._extents:
            self._measured += 1
            margin = self.scenario["envelope"]["stop_margin_m"]
            start, end = self._zone(geometry)
            others = [self._zone(other) for other in conflict.on_path]
            while True:  # grow to a fixed point: a chain of such zones is one
                joined = [(first, last) for first, last in others if first < end + margin and last > start - margin]
                grown = (min([start, *(first for first, _ in joined)]), max([end, *(last for _, last in joined)]))
                if grown == (start, end):
                    break
                start, end = grown
            vehicles, pedestrians = self.scenario["vehicles"], self.scenario["pedestrians"]
            body = (geometry, vehicles["length_m"], vehicles["width_m"] / 2)
            band = band_extent(*body, pedestrians["width_m"] / 2 + self.scenario["envelope"]["band_margin_m"])
            reach = band_extent(*body, pedestrians["width_m"] / 2, beyond_m=CORNER_M)
            self._extents[key] = (geometry.station - start, end - geometry.station, *band, *reach)
        return self._extents[key]

    def _person_crossings(self, person: Person, road: str, next_edge: str, x: float, y: float, heading: float) -> tuple[str, ...]:
        """The crossings a person is on or may walk over before its next edge: on a sidewalk, every
        crossing of a shortest way over the junction ahead; inside the junction, the one it is on or
        steps onto next and the way on from there (``ConflictMap.crossings_between``, ``crossings_ahead``)."""
        if person.where == (road, next_edge):
            return person.crossings
        person.where = (road, next_edge)
        edges = person.edges
        if road.startswith(":"):
            target = edges[person.index + 1] if person.index + 1 < len(edges) else None
            person.crossings = self.conflicts.crossings_ahead(road, next_edge, target)
            return person.crossings
        if person.index < len(edges) and edges[person.index] != road and road in edges[person.index:]:
            person.index = edges.index(road, person.index)
        if person.index + 1 >= len(edges):
            person.crossings = ()
            return person.crossings
        edge, following = edges[person.index], edges[person.index + 1]
        shared = self.conflicts.shared_junctions(edge, following)
        toward = None
        if len(shared) > 1:  # a turn back along the same road: the end it walks to
            net = self.conflicts.net
            toward = max(shared, key=lambda node: (net.getNode(node).getCoord()[0] - x) * math.sin(heading)
                         + (net.getNode(node).getCoord()[1] - y) * math.cos(heading))
        person.crossings = self.conflicts.crossings_between(edge, following, toward)
        return person.crossings

    def _direction(self, person: Person, crossing: str, x: float, y: float) -> tuple[float, float]:
        """The unit vector in which ``person`` walks over ``crossing``: away from the end it is nearer
        when first seen heading for it (its heading turns at the crossing's ends; its way does not)."""
        if crossing not in person.directions:
            (ax, ay), (bx, by) = self.conflicts.ends[crossing]
            length = math.hypot(bx - ax, by - ay) or 1.0
            sign = 1.0 if math.hypot(x - ax, y - ay) <= math.hypot(x - bx, y - by) else -1.0
            person.directions[crossing] = (sign * (bx - ax) / length, sign * (by - ay) / length)
        return person.directions[crossing]

    def pairs(self, vehicle_results: dict, person_results: dict, vehicles: dict[str, Vehicle],
              persons: dict[str, Person]) -> dict[str, np.ndarray]:
        """Every tracked (vehicle, pedestrian, crossing) pair with signed distances to its conflict.

        Signed: positive before the conflict point, negative past it. Tracked: from ``lookahead_s``
        at FAST speed before it until the vehicle's body and the pedestrian have cleared it.
        Columns of :data:`PAIR_COLUMNS`; empty without pairs.
        """
        sc = self.scenario
        lookahead_v = sc["lookahead_s"] * sc["vehicles"]["speed_mps"]
        lookahead_p = sc["lookahead_s"] * sc["pedestrians"]["speed_mps"]
        behind_v = sc["vehicles"]["length_m"] + 2 * sc["boxes"]["vehicle_m"]
        behind_p = 2 * sc["boxes"]["pedestrian_m"] + sc["vehicles"]["width_m"]
        road_id, position, angle_id, speed_id, next_id = tc.VAR_ROAD_ID, tc.VAR_POSITION, tc.VAR_ANGLE, tc.VAR_SPEED, tc.VAR_NEXT_EDGE
        # people near each crossing, as rows of a table: (id, x, y, sin and cos of heading, on it, speed, walk direction)
        walkers: dict[str, list[int]] = {}
        people: list[tuple] = []
        reach = self.conflicts.reach
        # sorted: the pair order (and so the random draws) must not depend on the interface's dict order
        for person_id, r in sorted(person_results.items()):
            road = r[road_id]
            x, y = r[position]
            heading = math.radians(r[angle_id])
            for crossing in self._person_crossings(persons[person_id], road, r[next_id], x, y, heading):
                cx, cy, half_length = reach[crossing]
                if math.hypot(x - cx, y - cy) > lookahead_p + half_length:
                    continue  # too far from every conflict point on this crossing
                walkers.setdefault(crossing, []).append(len(people))
                people.append((person_id, x, y, math.sin(heading), math.cos(heading), road == crossing, r[speed_id],
                               *self._direction(persons[person_id], crossing, x, y)))
        # (vehicle, conflict) within the lookahead of a crossing with people near it, and those people
        fast = sc["vehicles"]["speed_mps"]
        lane_id, lane_position, route_index, allowed = tc.VAR_LANE_ID, tc.VAR_LANEPOSITION, tc.VAR_ROUTE_INDEX, tc.VAR_ALLOWED_SPEED
        approaches: list[tuple] = []
        met: list[int] = []
        counts: list[int] = []
        for vehicle_id, r in sorted(vehicle_results.items()):
            for conflict in self.conflicts.conflicts(r[lane_id], vehicles[vehicle_id].route, r[route_index]):
                near = walkers.get(conflict.crossing)
                distance = conflict.offset - r[lane_position]
                if not near or not -behind_v <= distance <= lookahead_v:
                    continue
                (ax, ay), (bx, by) = self.conflicts.ends[conflict.crossing]
                approaches.append((vehicle_id, conflict.crossing, conflict.geometry, self.paths.index(conflict.geometry.path),
                                   conflict.geometry.station, distance, r[speed_id], min(r[allowed], fast),
                                   *r[position], r[angle_id], *conflict.point, *conflict.direction, ax, ay, bx - ax, by - ay,
                                   conflict.speed_limit, *self.extents(conflict)))
                met.extend(near)
                counts.append(len(near))
        self.near_people = {approach[0] for approach in approaches}
        if not approaches:
            return {}
        vehicle, crossing, geometry, path, *vehicle_columns = zip(*approaches)
        (path_station, distance, vehicle_speed, desired, vx, vy, vehicle_angle, cx, cy, ux, uy, ax, ay, crossing_x, crossing_y, speed_limit,
         before, after, low, high, reach_low, reach_high) = np.array(vehicle_columns, dtype=float)  # one value per approach
        candidate = np.repeat(np.arange(len(approaches)), counts)  # each candidate pair's approach
        person_id, *person_columns = zip(*people)
        at = np.array(met)
        px, py, sin_heading, cos_heading, on_crossing, person_speed, wx, wy = (np.array(column, dtype=float)[at] for column in person_columns)
        dx, dy = cx[candidate] - px, cy[candidate] - py
        # signed: negative for a person on the crossing walking away from the conflict point (past it)
        gap = np.where((on_crossing > 0) & (dx * sin_heading + dy * cos_heading < 0), -1.0, 1.0) * np.hypot(dx, dy)
        kept = np.flatnonzero((-behind_p <= gap) & (gap <= lookahead_p))
        if not len(kept):
            return {}
        approach = candidate[kept]
        pick = lambda values: values[kept]  # a candidate column's kept pairs
        of = lambda values: values[approach]  # an approach column's kept pairs
        dx, dy, wx, wy = pick(dx), pick(dy), pick(wx), pick(wy)
        low, high, reach_low, reach_high = of(low), of(high), of(reach_low), of(reach_high)
        forward = of(crossing_x) * wx + of(crossing_y) * wy > 0  # walks the crossing's way, or the other
        # the end it steps on at (the kerb): the crossing's first point walking its way, else its last
        kerb_x, kerb_y = of(ax) + np.where(forward, 0.0, of(crossing_x)), of(ay) + np.where(forward, 0.0, of(crossing_y))
        px, py = pick(px), pick(py)
        objects = lambda values: np.array(values, dtype=object)
        return {
            "vehicle": objects(vehicle)[approach], "person": objects(person_id)[at[kept]], "crossing": objects(crossing)[approach],
            "geometry": objects(geometry)[approach], "path": np.array(path)[approach], "path_station": of(path_station),
            "vehicle_distance": of(distance), "pedestrian_distance": pick(gap),
            "vehicle_speed": of(vehicle_speed), "vehicle_desired": of(desired), "vehicle_xy": np.stack([of(vx), of(vy)], axis=1),
            "vehicle_angle": of(vehicle_angle), "person_xy": np.stack([px, py], axis=1), "person_speed": pick(person_speed),
            "person_along": -(of(ux) * dx + of(uy) * dy), "person_across": -(dx * wx + dy * wy),
            "person_walk": pick(person_speed) * (pick(sin_heading) * wx + pick(cos_heading) * wy), "conflict_speed": of(speed_limit),
            "person_on_crossing": pick(on_crossing) > 0, "person_to_kerb": (kerb_x - px) * wx + (kerb_y - py) * wy,
            "zone_before": of(before), "zone_after": of(after),
            # the band in the person's own direction over the crossing
            "band_low": np.where(forward, low, -high), "band_high": np.where(forward, high, -low),
            "reach_low": np.where(forward, np.minimum(low, reach_low), np.minimum(-high, -reach_high)),
        }
