"""Keep clear at a junction (issue 23, item 4): SUMO's link state says where a turn will wait inside a
junction, and a policy car that would wait there on a crossing cannot count on leaving it.

The grid's junction E3: a car from E2E3 turning left into E3D3 drives over the crossing ``:E3_c2``
on its first internal lane (``:E3_8_0``, 4.07 m) and waits at its end (SUMO's internal junction)
while the link on into E3D3 is closed for the oncoming stream from E4E3, its body on the crossing.
Expected values come from the net file (lengths) and SUMO's own link state, read here directly."""

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from chicken_traffic.errors import ChickenInputError
from chicken_traffic.sumo import backend, nets
from chicken_traffic.sumo.runner import Run, tc
from chicken_traffic.sumo.scenario import load_scenario

from test_sumo_right_of_way import SCENARIOS

ROUTES = """<routes>
    <vType id="car" length="5" minGap="2.5" accel="2.6" decel="4.5" sigma="0"/>
    <flow id="oncoming" type="car" begin="0" end="40" period="2" departLane="best" departSpeed="max"><route edges="E4E3 E3E2"/></flow>
    <vehicle id="turn" type="car" depart="8" departPos="30" departLane="best" departSpeed="0"><route edges="E2E3 E3D3"/></vehicle>
    <vehicle id="late" type="car" depart="70" departPos="30" departLane="best" departSpeed="0"><route edges="E2E3 E3D3"/></vehicle>
</routes>
"""


def lane_lengths(net) -> dict[str, float]:
    return {lane.get("id"): float(lane.get("length")) for lane in ET.parse(net).getroot().iter("lane")}


def inner_link_waits(sim) -> bool:
    """SUMO's link from the turn's first internal lane on (to its second, via the internal junction):
    closed, or with a foe it must let pass, now. Tuples: (lane, priority, open, foe, via, ...)."""
    (link,) = [link for link in sim.lane.getLinks(":E3_8_0") if link[4]]
    return (not link[2]) or (link[3] and not link[1])


@pytest.fixture
def junction(tmp_path):
    net = nets.build_net("grid")
    routes = tmp_path / "turn.rou.xml"
    routes.write_text(ROUTES)
    scenario = load_scenario(SCENARIOS / "grid.toml")
    run = Run(scenario, "chicken", "sumo-default", tmp_path / "run", progress=False)
    sim = backend.simulator()
    sim.start([backend.binary("sumo"), "-n", str(net), "-r", str(routes), "--step-length", "0.5", "--no-step-log", "true",
               "--no-warnings", "true"])
    yield sim, run, lane_lengths(net)
    sim.close()


def observe(run, sim, vehicle: str = "turn") -> None:
    """The runner's per-step vehicle state, as its subscription would read it."""
    run._vehicle_results = {vehicle: {tc.VAR_LANE_ID: sim.vehicle.getLaneID(vehicle),
                                      tc.VAR_LANEPOSITION: sim.vehicle.getLanePosition(vehicle)}}


def pairs_with_zones(starts: list[float], clear: float, vehicle: str = "turn") -> dict[str, np.ndarray]:
    """One pair of the turning ``vehicle`` per zone start (m ahead of its front), each zone ``clear`` m long."""
    n = len(starts)
    return {"vehicle": np.array([vehicle] * n, dtype=object), "vehicle_distance": np.array(starts, dtype=float),
            "zone_before": np.zeros(n), "zone_after": np.full(n, clear)}


def test_a_turn_sumo_will_hold_on_the_crossing_cannot_leave_it(junction):
    sim, run, lengths = junction
    while not ("turn" in sim.vehicle.getIDList() and inner_link_waits(sim)):
        sim.simulationStep()
        assert sim.simulation.getTime() < 40, "the oncoming stream never closed the turn's inner link"
    observe(run, sim, "turn")
    assert sim.vehicle.getLaneID("turn") == "E2E3_1"
    # where SUMO will stop its front: the end of the first internal lane (net file lengths)
    stop = lengths["E2E3_1"] - sim.vehicle.getLanePosition("turn") + lengths[":E3_8_0"]
    pairs = pairs_with_zones([stop - 3.0, stop + 0.5, stop - 9.5], clear=9.0)
    held = run._held_in_junction(sim, pairs, np.ones(3, dtype=bool))
    # the stop inside the zone: held; a zone beyond the stop, or one the body has left there: free to leave
    assert held.tolist() == [True, False, False]
    assert not run._held_in_junction(sim, pairs, np.zeros(3, dtype=bool)).any()  # SUMO's own cars: not the runner's
    # what the rule keeps a policy car from: SUMO's own car enters and waits with its body on the crossing
    standing = 0.0
    while sim.simulation.getTime() < 40:
        sim.simulationStep()
        standing += 0.5 * (sim.vehicle.getLaneID("turn") == ":E3_8_0" and sim.vehicle.getSpeed("turn") < 0.1)
    x, y = sim.vehicle.getPosition("turn")
    assert standing > 10 and 292.8 + 3.0 < y <= 296.8  # :E3_c2 spans y 292.8 to 296.8: 3 m and more of it under the car


def test_an_open_inner_link_or_a_car_inside_the_junction_is_not_held(junction):
    sim, run, lengths = junction
    while "late" not in sim.vehicle.getIDList():  # departs at 70 s, long after the oncoming stream (to 40 s)
        sim.simulationStep()
    assert not inner_link_waits(sim) and sim.vehicle.getLaneID("late") == "E2E3_1"
    observe(run, sim, "late")
    stop = lengths["E2E3_1"] - sim.vehicle.getLanePosition("late") + lengths[":E3_8_0"]
    open_link = run._held_in_junction(sim, pairs_with_zones([stop - 3.0], 9.0, "late"), np.ones(1, dtype=bool))
    while sim.vehicle.getLaneID("late") != ":E3_8_0":
        sim.simulationStep()
    observe(run, sim, "late")  # in the junction already: nothing to wait before any more
    inside = run._held_in_junction(sim, pairs_with_zones([-1.0], 9.0, "late"), np.ones(1, dtype=bool))
    assert open_link.tolist() == inside.tolist() == [False]


def test_a_keep_clear_setting_other_than_junction_or_leader_is_refused(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('net = "grid"\n[envelope]\nkeep_clear = "never"\n')
    with pytest.raises(ChickenInputError, match=r"envelope\.keep_clear.*one of junction, leader.*'never'"):
        load_scenario(path)
