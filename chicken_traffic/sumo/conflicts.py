"""Where vehicle lanes meet pedestrian crossings on a SUMO net, read once with sumolib.

A *conflict* is the point where a vehicle lane's centre line crosses a crossing's centre line.
For every vehicle lane the tables give the conflicts ahead of (or just behind) a vehicle on it,
as arc length from the lane's start, so a vehicle's distance to a conflict is one subtraction of
its lane position. Pedestrians' distances are straight lines to the conflict point (their path
on the crossing is straight; on the approach this slightly understates the walk).

Which crossings a person walks over between two edges of its route is worked out as SUMO's
pedestrian model does it (``MSPModel_Striping::getNextLane``): the shortest way over the junction the
two edges share, through its walking areas and crossings only, walked in either direction.
"""

from __future__ import annotations

import hashlib
import heapq
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from chicken_traffic.errors import ChickenInputError
from chicken_traffic.sumo.geometry import CrossingPath, arc_lengths, points_at
from chicken_traffic.sumo.nets import crossings as read_crossings


PEDESTRIAN_PRIORITY_STATES = frozenset("MGg")
"""Link states that give the people entering a crossing the right of way: a zebra's major link ``M``
and a walk signal's green (``G``, ``g``); every other (``m`` at a priority junction, red ``r``, yellow
``y``, ``o`` a signal that is off) leaves it to the vehicles (SUMO's ``LinkState``)."""
PATH_TIE_M = 1.0
"""Ways over a junction whose lengths differ by less than this (m) count as equally short: SUMO's
router measures walking areas its own way, and on a real net two ways round a junction often differ
by centimetres of geometry (the OSM test net's diagonals: 26.62 m either way)."""


@dataclass(frozen=True)
class Conflict:
    """One vehicle path crossing one pedestrian crossing."""

    crossing: str
    offset: float
    """Arc length from the start of the lane the table is keyed by to the conflict point (m);
    negative when the vehicle is already past it."""
    point: tuple[float, float]
    direction: tuple[float, float] = (1.0, 0.0)
    """Unit vector of the vehicle's path at the conflict point (pedestrians are placed against it)."""
    speed_limit: float = float("inf")
    """The speed limit of the lane the conflict point lies on (m/s): a turning vehicle slows to it."""
    geometry: CrossingPath | None = None
    """The whole path and the crossing as polylines (shared by a path's tables): where bodies overlap."""
    on_path: tuple[CrossingPath, ...] = ()
    """The geometries of every crossing on the same path, this one's included (a car that cannot stand
    between two of them treats them as one zone)."""


@dataclass
class ConflictMap:
    """Conflict tables of one net.

    ``approach[(lane, next_edge)]``: a vehicle on normal ``lane`` whose route continues to
    ``next_edge``; ``internal[lane]``: a vehicle on junction-internal ``lane``;
    ``exit[(lane, previous_edge)]``: a vehicle that has just left the junction onto ``lane``.
    """

    approach: dict[tuple[str, str], list[Conflict]] = field(default_factory=dict)
    internal: dict[str, list[Conflict]] = field(default_factory=dict)
    exit: dict[tuple[str, str], list[Conflict]] = field(default_factory=dict)
    crossing_ids: list[str] = field(default_factory=list)
    reach: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    """crossing -> (x, y, r): its middle and half its length; every conflict point lies within r of it."""
    ends: dict[str, tuple[tuple[float, float], tuple[float, float]]] = field(default_factory=dict)
    """crossing -> the first and last points of its centre line (where people step on and off it)."""
    junctions: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    """junction with crossings -> (x, y, r): every point of its crossings lies within r of (x, y)."""
    crossing_junction: dict[str, str] = field(default_factory=dict)
    """crossing -> the junction it belongs to."""
    mid_block: frozenset[str] = frozenset()
    """Junctions with crossings where no two vehicle streams cross (at most two incoming roads): there a
    vehicle may drop SUMO's right of way (its only switch against yielding to people) without
    losing it against other vehicles."""
    net: object = None
    """The sumolib net (read with internal edges and pedestrian connections)."""
    digest: str = ""
    """A digest of the net file's bytes (what cached per-net results are keyed by)."""
    walking_areas: dict[tuple[str, str], str] = field(default_factory=dict)
    """(sidewalk edge, junction) -> the walking area where that edge's sidewalk meets the junction."""
    links: dict[str, list[tuple[str, str, float]]] = field(default_factory=dict)
    """walking area -> (crossing, walking area at its other end, cost in m) for every crossing from it."""
    entries: dict[str, tuple[tuple[str, int, str], ...]] = field(default_factory=dict)
    """crossing -> its links from the walking areas onto it, as (traffic light, link index, state in
    the net): where SUMO keeps who has the right of way (``M``: pedestrians, ``m``: vehicles; a
    signal's link, traffic light not empty, follows its phase)."""
    _between: dict[tuple[str, str], tuple[str, ...]] = field(default_factory=dict)
    _over: dict[tuple[str, str], tuple[str, ...]] = field(default_factory=dict)

    def conflicts(self, lane: str, route: tuple[str, ...], route_index: int) -> list[Conflict]:
        """The conflicts that matter to a vehicle on ``lane`` at ``route_index`` of ``route``."""
        if lane.startswith(":"):
            return self.internal.get(lane, [])
        found = []
        if route_index + 1 < len(route):
            found = self.approach.get((lane, route[route_index + 1]), [])
        if route_index > 0:
            found = found + self.exit.get((lane, route[route_index - 1]), [])
        return found

    def signals(self) -> tuple[str, ...]:
        """The traffic lights that control a crossing."""
        return tuple(sorted({light for links in self.entries.values() for light, _, _ in links if light}))

    def vehicle_priority(self, crossings: list[str], signal_states: dict[str, str]) -> np.ndarray:
        """Whether vehicles have the right of way on each crossing now: none of its entry links gives
        pedestrians priority (a zebra's ``M``, a walk signal's green ``G``/``g``). ``signal_states``:
        each traffic light of :meth:`signals` and its ``getRedYellowGreenState`` now. A crossing with
        no entry link (nobody is routed onto it) counts as pedestrians': the cautious reading."""
        def walkers_first(light: str, index: int, state: str) -> bool:
            return (signal_states[light][index] if light else state) in PEDESTRIAN_PRIORITY_STATES
        found = {crossing: bool(self.entries.get(crossing)) and not any(walkers_first(*link) for link in self.entries[crossing])
                 for crossing in set(crossings)}
        return np.array([found[crossing] for crossing in crossings], dtype=bool)

    def crossings_between(self, edge: str, next_edge: str, toward: str | None = None) -> tuple[str, ...]:
        """The crossings a pedestrian may walk over from ``edge`` to ``next_edge`` of its route: over
        the junction they share (:meth:`crossings_over`; ``toward``: the one the person walks to, where
        the two edges are the two directions of one road and share both ends), else (two edges apart,
        as a scenario's ``[from, to]``) along sumolib's shortest pedestrian path."""
        key = (edge, next_edge, toward)
        if key not in self._between:
            shared = [node for node in self.shared_junctions(edge, next_edge) if toward in (None, node)]
            local = [self.crossings_over(self.walking_areas[edge, node], self.walking_areas[next_edge, node]) for node in shared
                     if (edge, node) in self.walking_areas and (next_edge, node) in self.walking_areas]
            if local:
                self._between[key] = min(local, key=len)
            else:
                # sumolib's pedestrian graph is directed, but people walk edges both ways: try both.
                forward, backward = self._walk(edge, next_edge), self._walk(next_edge, edge)
                self._between[key] = forward if forward is not None else tuple(reversed(backward or ()))
        return self._between[key]

    def crossings_ahead(self, road: str, next_edge: str, target: str | None) -> tuple[str, ...]:
        """The crossings still ahead of a person on junction-internal ``road`` (a walking area or a
        crossing) whose next edge is ``next_edge`` and whose route goes on to normal edge ``target``
        (None at its end): the one it is on or steps onto next, then the way over the junction from there."""
        net = self.net
        if not net.hasEdge(road):
            return ()
        function = net.getEdge(road).getFunction()
        if function == "crossing":
            current, onward = road, next_edge  # heading for the walking area at its far end
        elif function == "walkingarea" and next_edge in self.crossing_junction:
            current = next_edge
            onward = next((area for crossing, area, _ in self.links.get(road, ()) if crossing == next_edge), "")
        else:
            return ()
        junction = self.crossing_junction[current]
        goal = self.walking_areas.get((target, junction)) if target else None
        rest = self.crossings_over(onward, goal) if goal and onward in self.links else ()
        return (current, *(c for c in rest if c != current))

    def crossings_over(self, start: str, goal: str) -> tuple[str, ...]:
        """Every crossing on a shortest way between two walking areas of one junction, nearest first.

        The cost of a way is its crossings' lengths plus its walking areas' (SUMO's router walks at
        one speed, so time is proportional to length). Where several ways are equally short (a
        diagonal over a square junction: two crossings either way round), SUMO's choice cannot be
        told in advance, so all of their crossings are returned: a vehicle reckons with either.
        """
        key = (start, goal)
        if key not in self._over:
            from_start, to_goal = self._costs(start), self._costs(goal)
            best = from_start.get(goal, math.inf)
            found = sorted((from_start[area], crossing) for area in from_start for crossing, other, cost in self.links.get(area, ())
                           if other in to_goal and from_start[area] + cost + to_goal[other] <= best + PATH_TIE_M)
            self._over[key] = tuple(dict.fromkeys(crossing for _, crossing in found))
        return self._over[key]

    def _costs(self, start: str) -> dict[str, float]:
        """Least cost (m) from walking area ``start`` to each walking area of its junction (Dijkstra)."""
        costs, frontier = {start: 0.0}, [(0.0, start)]
        while frontier:
            cost, area = heapq.heappop(frontier)
            if cost > costs[area]:
                continue
            for _, other, step in self.links.get(area, ()):
                if cost + step < costs.get(other, math.inf):
                    costs[other] = cost + step
                    heapq.heappush(frontier, (cost + step, other))
        return costs

    def shared_junctions(self, edge: str, next_edge: str) -> list[str]:
        """The junctions both edges end at (two for the two directions of one road)."""
        ends = lambda e: (e.getFromNode().getID(), e.getToNode().getID())
        if not (self.net.hasEdge(edge) and self.net.hasEdge(next_edge)):
            return []
        theirs = ends(self.net.getEdge(next_edge))
        return [node for node in dict.fromkeys(ends(self.net.getEdge(edge))) if node in theirs]

    def _walk(self, start: str, end: str) -> tuple[str, ...] | None:
        """The crossings on sumolib's shortest pedestrian path, or None without a path."""
        net = self.net
        if not (net.hasEdge(start) and net.hasEdge(end)):
            return None
        path, _ = net.getShortestPath(net.getEdge(start), net.getEdge(end), vClass="pedestrian", withInternal=True)
        return None if path is None else tuple(e.getID() for e in path if e.getFunction() == "crossing")


def _intersection(polyline: np.ndarray, a: np.ndarray, b: np.ndarray) -> float | None:
    """Arc length along ``polyline`` of its first crossing with segment ``a``-``b``, or None."""
    travelled = 0.0
    direction = b - a
    for start, end in zip(polyline[:-1], polyline[1:]):
        segment = end - start
        denominator = segment[0] * direction[1] - segment[1] * direction[0]
        length = float(np.hypot(*segment))
        if abs(denominator) > 1e-12:
            offset = a - start
            t = (offset[0] * direction[1] - offset[1] * direction[0]) / denominator
            u = (offset[0] * segment[1] - offset[1] * segment[0]) / denominator
            if 0.0 <= t <= 1.0 and 0.0 <= u <= 1.0:
                return travelled + t * length
        travelled += length
    return None


def _via_chain(connection, net) -> list:
    """The junction-internal lanes a connection drives through, in order."""
    chain = []
    via = connection.getViaLaneID()
    while via:
        lane = net.getLane(via)
        chain.append(lane)
        outgoing = lane.getOutgoing()
        via = outgoing[0].getViaLaneID() if outgoing else ""
    return chain


def build_conflict_map(net_path: Path) -> ConflictMap:
    """Read the net and tabulate every vehicle-lane / crossing conflict at every junction.

    Raises ChickenInputError for a net without crossings: there is nothing to simulate.
    """
    import sumolib

    crossing_edges = read_crossings(net_path)
    if not crossing_edges:
        raise ChickenInputError(f"net {net_path} has no pedestrian crossings; build it with crossings (see sumo_nets/)")
    try:
        net = sumolib.net.readNet(str(net_path), withInternal=True, withPedestrianConnections=True)
    except Exception as exc:  # sumolib raises whatever its SAX handler met
        raise ChickenInputError(f"net file {net_path} could not be read by sumolib: {exc}") from None
    by_node: dict[str, list[tuple[str, np.ndarray, float]]] = {}
    reach: dict[str, tuple[float, float, float]] = {}
    ends: dict[str, tuple[tuple[float, float], tuple[float, float]]] = {}
    for crossing_id in crossing_edges:
        edge = net.getEdge(crossing_id)
        lane = edge.getLanes()[0]
        shape = _distinct(np.asarray(lane.getShape(), dtype=float))
        by_node.setdefault(edge.getFromNode().getID(), []).append((crossing_id, shape, lane.getWidth() / 2))
        middle = (shape[0] + shape[-1]) / 2
        reach[crossing_id] = (float(middle[0]), float(middle[1]), float(np.max(np.hypot(*(shape - middle).T))))
        ends[crossing_id] = ((float(shape[0][0]), float(shape[0][1])), (float(shape[-1][0]), float(shape[-1][1])))
    junctions = {}
    for node_id, node_crossings in by_node.items():
        x, y = net.getNode(node_id).getCoord()[:2]
        radius = max(float(np.max(np.hypot(shape[:, 0] - x, shape[:, 1] - y))) for _, shape, _ in node_crossings)
        junctions[node_id] = (float(x), float(y), radius)
    roads_in = lambda node_id: [e for e in net.getNode(node_id).getIncoming() if e.getFunction() == "" and e.allows("passenger")]
    mid_block = frozenset(node_id for node_id in by_node if len(roads_in(node_id)) <= 2)
    crossing_junction = {crossing_id: node_id for node_id, found in by_node.items() for crossing_id, _, _ in found}
    digest = hashlib.sha256(Path(net_path).read_bytes()).hexdigest()[:16]
    table = ConflictMap(crossing_ids=sorted(crossing_edges), net=net, reach=reach, ends=ends, junctions=junctions,
                        crossing_junction=crossing_junction, mid_block=mid_block, digest=digest)
    _add_walking_areas(table, net)
    for edge in net.getEdges(withInternal=False):
        node_crossings = by_node.get(edge.getToNode().getID())
        if not node_crossings or not edge.allows("passenger"):
            continue
        for lane in edge.getLanes():
            for connection in lane.getOutgoing():
                _add_path(table, lane, connection, net, node_crossings)
    return table


def _add_walking_areas(table: ConflictMap, net) -> None:
    """Tabulate where sidewalks meet walking areas and which crossings join walking areas (both ways:
    SUMO's pedestrian connections run one way, people walk them either way)."""
    lengths = {}
    for area in net.getEdges(withInternal=True):
        if area.getFunction() != "walkingarea":
            continue
        node, lengths[area.getID()] = area.getFromNode().getID(), area.getLanes()[0].getLength()
        for edge in [*area.getOutgoing(), *area.getIncoming()]:
            if edge.getFunction() == "":
                table.walking_areas[edge.getID(), node] = area.getID()
    for crossing_id in table.crossing_ids:
        crossing = net.getEdge(crossing_id)
        table.entries[crossing_id] = tuple(
            (connection.getTLSID() or "", connection.getTLLinkIndex(), connection.getState())
            for area in crossing.getIncoming() if area.getID() in lengths
            for lane in area.getLanes() for connection in lane.getOutgoing() if connection.getTo() is crossing)
        areas = [e.getID() for e in [*crossing.getIncoming(), *crossing.getOutgoing()] if e.getID() in lengths]
        if len(areas) != 2:
            continue  # a crossing without a walking area at both ends: nobody is routed over it
        first, last = areas
        cost = crossing.getLanes()[0].getLength() + (lengths[first] + lengths[last]) / 2
        table.links.setdefault(first, []).append((crossing_id, last, cost))
        table.links.setdefault(last, []).append((crossing_id, first, cost))


def _add_path(table: ConflictMap, lane, connection, net, node_crossings) -> None:
    """Enter the conflicts of one path (lane, internal lanes, next lane) into the three tables."""
    path = [lane, *_via_chain(connection, net), connection.getToLane()]
    starts = np.concatenate([[0.0], np.cumsum([p.getLength() for p in path[:-1]])])
    shapes = [_distinct(np.asarray(piece.getShape(), dtype=float)) for piece in path]
    polyline = _joined(shapes)
    found: list[tuple[float, Conflict]] = []
    for crossing_id, shape, half_width in node_crossings:
        for piece, start, shape_points in zip(path, starts, shapes):
            offset = _intersection(shape_points, shape[0], shape[-1])
            if offset is not None:
                s = float(start + offset)
                at, heading = points_at(shape_points, arc_lengths(shape_points), np.array([offset]))
                point, direction = (float(at[0, 0]), float(at[0, 1])), (float(heading[0, 0]), float(heading[0, 1]))
                station = _intersection(polyline, shape[0], shape[-1])
                geometry = CrossingPath(polyline, shape, half_width, float(station if station is not None else s),
                                        f"{lane.getID()}>{path[-1].getID()}@{crossing_id}")
                found.append((s, Conflict(crossing_id, s, point, direction, piece.getSpeed(), geometry)))
                break
    if not found:
        return
    found.sort(key=lambda item: item[0])
    on_path = tuple(c.geometry for _, c in found)
    shifted = lambda shift: [replace(c, offset=c.offset - shift, on_path=on_path) for _, c in found]
    table.approach.setdefault((lane.getID(), connection.getTo().getID()), []).extend(shifted(0.0))
    for piece, start in zip(path[1:-1], starts[1:-1]):
        table.internal.setdefault(piece.getID(), []).extend(shifted(float(start)))
    exit_key = (path[-1].getID(), lane.getEdge().getID())
    table.exit.setdefault(exit_key, []).extend(shifted(float(starts[-1])))


def _joined(shapes: list[np.ndarray]) -> np.ndarray:
    """Consecutive lane shapes as one polyline, without the repeated point where one lane meets the next."""
    return _distinct(np.concatenate(shapes))


def _distinct(points: np.ndarray) -> np.ndarray:
    """A shape ((N, 2)) without the points that repeat the one before: netconvert writes them, and
    internal lanes with all their points at one place, into real nets; SUMO loads them. What is left
    has a direction on every segment, and a shape at one place is one point, which no path crosses."""
    keep = np.concatenate([[True], np.hypot(*np.diff(points, axis=0).T) > 1e-9])
    return points[keep]
