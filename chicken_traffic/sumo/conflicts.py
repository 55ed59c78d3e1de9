"""Where vehicle lanes meet pedestrian crossings on a SUMO net, read once with sumolib.

A *conflict* is the point where a vehicle lane's centre line crosses a crossing's centre line.
For every vehicle lane the tables give the conflicts ahead of (or just behind) a vehicle on it,
as arc length from the lane's start, so a vehicle's distance to a conflict is one subtraction of
its lane position. Pedestrians' distances are straight lines to the conflict point (their path
on the crossing is straight; on the approach this slightly understates the walk).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from chicken_traffic.errors import ChickenInputError
from chicken_traffic.sumo.geometry import CrossingPath, arc_lengths, points_at
from chicken_traffic.sumo.nets import crossings as read_crossings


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
    _between: dict[tuple[str, str], tuple[str, ...]] = field(default_factory=dict)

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

    def crossings_between(self, edge: str, next_edge: str) -> tuple[str, ...]:
        """The crossings a pedestrian walks over between two consecutive edges of its route."""
        key = (edge, next_edge)
        if key not in self._between:
            # sumolib's pedestrian graph is directed, but people walk edges both ways: try both.
            forward, backward = self._walk(edge, next_edge), self._walk(next_edge, edge)
            self._between[key] = forward if forward is not None else tuple(reversed(backward or ()))
        return self._between[key]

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
        shape = np.asarray(lane.getShape(), dtype=float)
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
    table = ConflictMap(crossing_ids=sorted(crossing_edges), net=net, reach=reach, ends=ends, junctions=junctions,
                        crossing_junction=crossing_junction, mid_block=mid_block)
    for edge in net.getEdges(withInternal=False):
        node_crossings = by_node.get(edge.getToNode().getID())
        if not node_crossings or not edge.allows("passenger"):
            continue
        for lane in edge.getLanes():
            for connection in lane.getOutgoing():
                _add_path(table, lane, connection, net, node_crossings)
    return table


def _add_path(table: ConflictMap, lane, connection, net, node_crossings) -> None:
    """Enter the conflicts of one path (lane, internal lanes, next lane) into the three tables."""
    path = [lane, *_via_chain(connection, net), connection.getToLane()]
    starts = np.concatenate([[0.0], np.cumsum([p.getLength() for p in path[:-1]])])
    polyline = _joined([np.asarray(piece.getShape(), dtype=float) for piece in path])
    found: list[tuple[float, Conflict]] = []
    for crossing_id, shape, half_width in node_crossings:
        for piece, start in zip(path, starts):
            shape_points = np.asarray(piece.getShape(), dtype=float)
            offset = _intersection(shape_points, shape[0], shape[-1])
            if offset is not None:
                s = float(start + offset)
                at, heading = points_at(shape_points, arc_lengths(shape_points), np.array([offset]))
                point, direction = (float(at[0, 0]), float(at[0, 1])), (float(heading[0, 0]), float(heading[0, 1]))
                station = _intersection(polyline, shape[0], shape[-1])
                geometry = CrossingPath(polyline, shape, half_width, float(station if station is not None else s))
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
    points = np.concatenate(shapes)
    keep = np.concatenate([[True], np.hypot(*np.diff(points, axis=0).T) > 1e-9])
    return points[keep]
