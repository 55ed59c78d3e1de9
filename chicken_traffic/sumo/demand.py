"""A scenario's traffic as a SUMO route file: vehicle trips and walking persons, drawn from its seed.

The draw does not depend on the policies, so every policy of a comparison meets the same traffic.
Vehicles driven by the policy get vType ``controlled``, the others ``plain``; pedestrians ``walker``.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path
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


def _far_end_pos(conflicts: ConflictMap, edge: str, crossing: str, distance: float | None = None) -> float:
    """Position on ``edge`` at ``distance`` from ``crossing``'s nearest conflict point (None: the far end)."""
    points = np.asarray([c.point for table in conflicts.internal.values() for c in table if c.crossing == crossing])
    lane = conflicts.net.getEdge(edge).getLanes()[0]
    shape = np.asarray(lane.getShape(), dtype=float)
    cumulative = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(shape, axis=0).T))])
    along = np.linspace(0.0, cumulative[-1], 200)
    xy = np.stack([np.interp(along, cumulative, shape[:, i]) for i in (0, 1)], axis=1)
    gap = np.min(np.linalg.norm(xy[:, None, :] - points[None], axis=2), axis=1)
    scale = lane.getLength() / cumulative[-1]  # lane positions are in the lane's own length
    if distance is None:
        return float(along[np.argmax(gap)] * scale)
    if not gap.min() <= distance <= gap.max():
        raise ChickenInputError(f"pedestrians.start_distance_m = {distance:g} does not fit on edge {edge!r} (allowed here: {gap.min():.1f} to {gap.max():.1f} m)")
    return float(along[np.argmin(np.abs(gap - distance))] * scale)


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


def write_routes(scenario: Scenario, conflicts: ConflictMap, path: Path, pedestrian_ignores_vehicles: bool) -> set[str]:
    """Write the route file; returns the ids of the vehicles the policy drives."""
    check_routes(scenario, conflicts)
    rng = np.random.default_rng(np.random.SeedSequence(scenario["seed"]).spawn(3)[2])
    duration = scenario["duration_s"]
    v, p = scenario["vehicles"], scenario["pedestrians"]
    items: list[tuple[float, ET.Element]] = []

    drivable = _edges(conflicts, "passenger") if v["demand"] == "random" else []
    vehicle_times = []
    for route in v["routes"] if v["demand"] == "routes" else [[]]:
        for time in departures(rng, v["per_hour"], duration, v["arrivals"]):
            trip = list(route) or [str(e) for e in rng.choice(drivable, size=2, replace=False)]
            controlled = rng.random() < scenario["chicken_share"]
            attributes = {"type": CONTROLLED if controlled else PLAIN, "depart": f"{time:.2f}", "from": trip[0], "to": trip[1],
                          "departSpeed": "max", "departLane": "best"}
            position = _vehicle_depart_pos(conflicts, trip, v["start_distance_m"]) if route else None
            if position is not None:
                attributes["departPos"] = f"{position:.2f}"
            items.append((time, ET.Element("trip", attributes)))
            vehicle_times.append(time)

    pedestrian_times: list[tuple[float, list[str]]] = []
    if p["paired"]:
        for index, time in enumerate(sorted(vehicle_times)):
            pedestrian_times.append((time + rng.uniform(*p["start_delay_s"]), p["routes"][index % len(p["routes"])]))
    elif p["demand"] == "routes":
        pedestrian_times = [(t, route) for route in p["routes"] for t in departures(rng, p["per_hour"], duration, p["arrivals"])]
    else:
        walkable = _edges(conflicts, "pedestrian")
        pedestrian_times = [(t, [str(e) for e in rng.choice(walkable, size=2, replace=False)]) for t in departures(rng, p["per_hour"], duration, p["arrivals"])]
    for time, route in pedestrian_times:
        person = ET.Element("person", {"type": WALKER, "depart": f"{time:.2f}"})
        walk = {"from": route[0], "to": route[1]}
        if p["demand"] == "routes":  # start and end as far from the crossing as the edges allow, or as given
            crossings = conflicts.crossings_between(*route)
            low, high = p["start_distance_m"]
            start = _far_end_pos(conflicts, route[0], crossings[0], rng.uniform(low, high) if high > 0 else None)
            person.set("departPos", f"{start:.2f}")
            walk["arrivalPos"] = f"{_far_end_pos(conflicts, route[1], crossings[-1]):.2f}"
        else:
            person.set("departPos", "random")
            walk["arrivalPos"] = "random"
        ET.SubElement(person, "walk", walk)
        items.append((time, person))

    items.sort(key=lambda item: item[0])
    root = ET.Element("routes")
    root.extend(_vtypes(scenario, pedestrian_ignores_vehicles))
    for index, (_, element) in enumerate(items):
        element.set("id", f"{'v' if element.tag == 'trip' else 'p'}{index}")
        root.append(element)
    ET.indent(root)
    path.parent.mkdir(parents=True, exist_ok=True)
    with open_text(path, "w") as handle:
        ET.ElementTree(root).write(handle, encoding="unicode", xml_declaration=True)
    return {element.get("id") for _, element in items if element.get("type") == CONTROLLED}
