"""A scenario's traffic as a SUMO route file: vehicle trips and walking persons, drawn from its seed.

The draw does not depend on the policies, so every policy of a comparison meets the same traffic.
Vehicles driven by the policy get vType ``controlled``, the others ``plain``; pedestrians ``walker``.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from chicken_traffic.errors import ChickenInputError
from chicken_traffic.sumo.conflicts import ConflictMap
from chicken_traffic.sumo.metrics import open_text
from chicken_traffic.sumo.scenario import Scenario

CONTROLLED, PLAIN, WALKER = "controlled", "plain", "walker"


def departures(rng: np.random.Generator, per_hour: float, duration: float, arrivals: str) -> np.ndarray:
    """Departure times in [0, duration): a Poisson process or a regular schedule of ``per_hour``."""
    if per_hour <= 0:
        return np.zeros(0)
    if arrivals == "regular":
        return np.arange(0.0, duration, 3600.0 / per_hour)
    gaps = rng.exponential(3600.0 / per_hour, size=int(per_hour * duration / 3600.0 * 1.5) + 20)
    times = np.cumsum(gaps)
    return times[times < duration]


def _vtypes(scenario: Scenario, pedestrian_ignores_vehicles: bool) -> list[ET.Element]:
    v, p = scenario["vehicles"], scenario["pedestrians"]
    common = {
        "maxSpeed": f"{v['speed_mps']:g}", "length": f"{v['length_m']:g}", "width": f"{v['width_m']:g}",
        "accel": f"{v['accel_mps2']:g}", "decel": f"{v['decel_mps2']:g}",
        "emergencyDecel": f"{v['emergency_decel_mps2']:g}", "speedDev": "0", "minGap": "2.0",
    }
    walker = {"id": WALKER, "vClass": "pedestrian", "speedDev": "0", "width": f"{p['width_m']:g}",
              "maxSpeed": f"{p['speed_mps']:g}", "desiredMaxSpeed": f"{p['speed_mps']:g}"}
    if pedestrian_ignores_vehicles:  # at crossings without pedestrian priority: walk on regardless
        walker |= {"jmIgnoreFoeProb": "1", "jmIgnoreFoeSpeed": "100"}
    return [
        ET.Element("vType", {"id": CONTROLLED, **common, "color": "1,0.6,0"}),
        ET.Element("vType", {"id": PLAIN, **common}),
        ET.Element("vType", walker),
    ]


def _edges(conflicts: ConflictMap, vclass: str) -> list[str]:
    """Where random trips of ``vclass`` start and end: the edges of the largest part of the net in
    which every edge reaches every other (a real net has dead ends, one-way stubs and islands from
    which no route leads back; a trip there would never arrive). A net without such a part (a single
    street, every edge one way through) keeps all its edges."""
    net = conflicts.net
    edges = [e for e in net.getEdges(withInternal=False) if e.allows(vclass)]
    if vclass == "pedestrian":
        parts = _walkable_parts(conflicts, edges)
    else:
        parts = _strongly_connected([e.getID() for e in edges], {
            e.getID(): [o.getID() for o in e.getOutgoing() if o.allows(vclass)] for e in edges})
    largest = max(parts, key=len) if parts else set()
    return sorted(largest) if len(largest) > 1 else sorted(e.getID() for e in edges)


def _strongly_connected(nodes: list[str], successors: dict[str, list[str]]) -> list[set[str]]:
    """Strongly connected components of a directed graph (Kosaraju, iterative: city nets are deep)."""
    order, seen = [], set()
    for start in nodes:
        if start in seen:
            continue
        seen.add(start)
        stack = [(start, iter(successors.get(start, ())))]
        while stack:
            node, children = stack[-1]
            child = next((c for c in children if c not in seen and c in successors), None)
            if child is None:
                order.append(node)
                stack.pop()
            else:
                seen.add(child)
                stack.append((child, iter(successors[child])))
    predecessors: dict[str, list[str]] = {node: [] for node in nodes}
    for node, children in successors.items():
        for child in children:
            if child in predecessors:
                predecessors[child].append(node)
    parts, assigned = [], set()
    for start in reversed(order):
        if start in assigned:
            continue
        part, stack = set(), [start]
        assigned.add(start)
        while stack:
            node = stack.pop()
            part.add(node)
            for parent in predecessors[node]:
                if parent not in assigned:
                    assigned.add(parent)
                    stack.append(parent)
        parts.append(part)
    return parts


def _walkable_parts(conflicts: ConflictMap, edges: list) -> list[set[str]]:
    """Sidewalks joined by the walking areas at their ends and the crossings between those (people
    walk every sidewalk both ways, so connected is enough)."""
    parent: dict[str, str] = {}

    def root(item: str) -> str:
        while parent.setdefault(item, item) != item:
            parent[item] = parent[parent[item]]
            item = parent[item]
        return item

    for edge in edges:
        root(edge.getID())
        for node in (edge.getFromNode().getID(), edge.getToNode().getID()):
            area = conflicts.walking_areas.get((edge.getID(), node))
            if area:
                parent[root(edge.getID())] = root(area)
    for area, links in conflicts.links.items():
        for _, other, _ in links:
            parent[root(area)] = root(other)
    parts: dict[str, set[str]] = {}
    for edge in edges:
        parts.setdefault(root(edge.getID()), set()).add(edge.getID())
    return list(parts.values())


def _vehicle_depart_pos(conflicts: ConflictMap, route: list[str], distance: float) -> float | None:
    """Lane position on the first edge that lies ``distance`` before the route's first conflict."""
    if distance <= 0:
        return None
    edge = conflicts.net.getEdge(route[0])
    for lane in edge.getLanes():
        for conflict in conflicts.approach.get((lane.getID(), route[1]), []):
            position = conflict.offset - distance
            if 0 <= position <= lane.getLength():
                return position
    raise ChickenInputError(f"vehicles.start_distance_m = {distance:g} does not fit on edge {route[0]!r} before its conflict")


class _FarEnds:
    """Positions on a sidewalk edge by their distance from a crossing's nearest conflict point, the
    edge's profile sampled once per (edge, crossing): a route file of many people reuses it."""

    def __init__(self, conflicts: ConflictMap) -> None:
        self.conflicts = conflicts
        self._profiles: dict[tuple[str, str], tuple[np.ndarray, np.ndarray, float]] = {}

    def _profile(self, edge: str, crossing: str) -> tuple[np.ndarray, np.ndarray, float]:
        """Lane positions sampled along ``edge``, their distance from ``crossing``'s nearest conflict point
        and the position farthest from it."""
        if (edge, crossing) not in self._profiles:
            conflicts = self.conflicts
            points = np.asarray([c.point for table in conflicts.internal.values() for c in table if c.crossing == crossing])
            lane = conflicts.net.getEdge(edge).getLanes()[0]
            shape = np.asarray(lane.getShape(), dtype=float)
            cumulative = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(shape, axis=0).T))])
            along = np.linspace(0.0, cumulative[-1], 200)
            xy = np.stack([np.interp(along, cumulative, shape[:, i]) for i in (0, 1)], axis=1)
            gap = np.min(np.linalg.norm(xy[:, None, :] - points[None], axis=2), axis=1)
            positions = along * lane.getLength() / cumulative[-1]  # in the lane's own length
            self._profiles[edge, crossing] = (positions, gap, float(positions[np.argmax(gap)]))
        return self._profiles[edge, crossing]

    def position(self, edge: str, crossing: str, distance: float | None = None) -> float:
        """Position on ``edge`` at ``distance`` from ``crossing``'s nearest conflict point (None: the far end)."""
        positions, gap, far_end = self._profile(edge, crossing)
        if distance is None:
            return far_end
        if not gap.min() <= distance <= gap.max():
            raise ChickenInputError(f"pedestrians.start_distance_m = {distance:g} does not fit on edge {edge!r} "
                                    f"(allowed here: {gap.min():.1f} to {gap.max():.1f} m)")
        return float(positions[np.argmin(np.abs(gap - distance))])


def check_routes(scenario: Scenario, conflicts: ConflictMap) -> None:
    """Every route's edges exist; every pedestrian route walks over a crossing."""
    net = conflicts.net
    for table, vclass in (("vehicles", "passenger"), ("pedestrians", "pedestrian")):
        if scenario[table]["demand"] != "routes":
            continue
        for route in scenario[table]["routes"]:
            for edge in route:
                if not net.hasEdge(edge) or not net.getEdge(edge).allows(vclass):
                    raise ChickenInputError(f"{table}.routes: edge {edge!r} is not in the net or does not allow {vclass}s")
            if table == "pedestrians" and not conflicts.crossings_between(*route):
                raise ChickenInputError(f"pedestrians.routes: a person walking {route[0]} -> {route[1]} never reaches a crossing")


def _attributes(values: dict[str, str]) -> str:
    return " ".join(f"{key}={quoteattr(value)}" for key, value in values.items())


def write_routes(scenario: Scenario, conflicts: ConflictMap, path: Path, pedestrian_ignores_vehicles: bool) -> set[str]:
    """Write the route file; returns the ids of the vehicles the policy drives.

    The file is written as it is formatted, one agent a line (a million people: about 10 s, kept as
    text in memory only a line at a time); agents are numbered in departure order.
    """
    check_routes(scenario, conflicts)
    rng = np.random.default_rng(np.random.SeedSequence(scenario["seed"]).spawn(3)[2])
    duration = scenario["duration_s"]
    v, p = scenario["vehicles"], scenario["pedestrians"]

    drivable = _edges(conflicts, "passenger") if v["demand"] == "random" else []
    trips: list[tuple[float, str, bool]] = []  # (departure, the trip's attributes after its id, controlled)
    for route in v["routes"] if v["demand"] == "routes" else [[]]:
        for time in departures(rng, v["per_hour"], duration, v["arrivals"]):
            trip = list(route) or [str(e) for e in rng.choice(drivable, size=2, replace=False)]
            controlled = rng.random() < scenario["chicken_share"]
            attributes = {"type": CONTROLLED if controlled else PLAIN, "depart": f"{time:.2f}", "from": trip[0], "to": trip[1],
                          "departSpeed": "max", "departLane": "best"}
            position = _vehicle_depart_pos(conflicts, trip, v["start_distance_m"]) if route else None
            if position is not None:
                attributes["departPos"] = f"{position:.2f}"
            trips.append((time, _attributes(attributes), controlled))

    # people as arrays (times, route, start, arrival): a million of them are a few tens of MB
    routes: list[list[str]]
    if p["paired"]:
        vehicle_times = sorted(time for time, _, _ in trips)
        times = np.array([time + rng.uniform(*p["start_delay_s"]) for time in vehicle_times])
        routes, route_of = p["routes"], np.arange(len(vehicle_times)) % len(p["routes"])
    elif p["demand"] == "routes":
        drawn = [departures(rng, p["per_hour"], duration, p["arrivals"]) for _ in p["routes"]]
        times, routes = np.concatenate([np.zeros(0), *drawn]), p["routes"]
        route_of = np.repeat(np.arange(len(routes)), [len(t) for t in drawn])
    else:
        walkable = _edges(conflicts, "pedestrian")
        times = departures(rng, p["per_hour"], duration, p["arrivals"])
        routes = [[str(e) for e in rng.choice(walkable, size=2, replace=False)] for _ in times]
        route_of = np.arange(len(times))
    starts = arrivals = None
    if p["demand"] == "routes":  # start and end as far from the crossing as the edges allow, or as given
        ends, low, high = _FarEnds(conflicts), *p["start_distance_m"]
        crossings = [conflicts.crossings_between(*route) for route in routes]
        starts, arrivals = np.empty(len(times)), np.empty(len(times))
        for i, r in enumerate(route_of.tolist()):
            starts[i] = ends.position(routes[r][0], crossings[r][0], rng.uniform(low, high) if high > 0 else None)
            arrivals[i] = ends.position(routes[r][1], crossings[r][-1])

    walks = [_attributes({"from": route[0], "to": route[1]}) for route in routes]
    # every agent in departure order, vehicles before people at the same time (a stable sort)
    order = np.argsort(np.concatenate([np.array([time for time, _, _ in trips]), times]), kind="stable")
    controlled_ids = set()
    path.parent.mkdir(parents=True, exist_ok=True)
    with open_text(path, "w") as handle:
        handle.write('<?xml version="1.0" encoding="UTF-8"?>\n<routes>\n')
        for vtype in _vtypes(scenario, pedestrian_ignores_vehicles):
            handle.write(f"    <vType {_attributes(vtype.attrib)}/>\n")
        for index, item in enumerate(order.tolist()):
            if item < len(trips):
                _, attributes, controlled = trips[item]
                if controlled:
                    controlled_ids.add(f"v{index}")
                handle.write(f'    <trip id="v{index}" {attributes}/>\n')
                continue
            person = item - len(trips)
            start, end = (f"{starts[person]:.2f}", f"{arrivals[person]:.2f}") if starts is not None else ("random", "random")
            handle.write(f'    <person id="p{index}" type="{WALKER}" depart="{times[person]:.2f}" departPos="{start}">\n'
                         f'        <walk {walks[route_of[person]]} arrivalPos="{end}"/>\n    </person>\n')
        handle.write("</routes>\n")
    return controlled_ids
