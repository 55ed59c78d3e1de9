"""People walking a net in SUMO, to check the crossing prediction against SUMO's own routing."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from chicken_traffic.sumo import backend
from chicken_traffic.sumo.conflicts import ConflictMap
from chicken_traffic.sumo.pairing import PairFinder, Person


def unforeseen_crossings(net_path: Path, conflicts: ConflictMap, sidewalks: list[str], people: int, end_s: float,
                         folder: Path, seed: int) -> tuple[int, list[tuple]]:
    """Walk ``people`` between random ``sidewalks`` in SUMO (one every half second) until ``end_s``;
    returns how many times someone stepped onto a crossing, and those steps whose crossing was not
    among the ones predicted while the person was still on the sidewalk before it."""
    rng = np.random.default_rng(seed)
    routes = ET.Element("routes")
    for index in range(people):
        start, end = rng.choice(sidewalks, size=2, replace=False)
        person = ET.SubElement(routes, "person", id=f"p{index}", depart=f"{index * 0.5:.1f}", departPos="random")
        ET.SubElement(person, "walk", {"from": str(start), "to": str(end), "arrivalPos": "random"})
    routes_path = folder / "walks.rou.xml"
    ET.ElementTree(routes).write(routes_path)
    sim = backend.simulator()
    sim.start([backend.binary("sumo"), "-n", str(net_path), "-r", str(routes_path), "--end", f"{end_s:g}", "--no-step-log", "true",
               "--no-warnings", "true", "--pedestrian.striping.dawdling", "0"])
    finder, persons, foreseen, last_road, walked, missed = PairFinder(conflicts, scenario=None), {}, {}, {}, 0, []
    try:
        while sim.simulation.getTime() < end_s:
            sim.simulationStep()
            for person_id in sim.person.getIDList():
                person = persons.setdefault(person_id, Person(tuple(sim.person.getEdges(person_id))))
                road, (x, y) = sim.person.getRoadID(person_id), sim.person.getPosition(person_id)
                ahead = finder._person_crossings(person, road, sim.person.getNextEdge(person_id), x, y,
                                                 math.radians(sim.person.getAngle(person_id)))
                if not road.startswith(":"):
                    foreseen[person_id] = ahead
                elif road in conflicts.crossing_junction and last_road.get(person_id) != road:
                    walked += 1
                    if road not in foreseen.get(person_id, ()):
                        missed.append((person_id, road, foreseen.get(person_id)))
                last_road[person_id] = road
    finally:
        sim.close()
    return walked, missed
