"""Any net SUMO loads, loads (issue 23): netconvert writes internal lanes of zero length and shapes
with repeated points into real nets, and the conflict tables, their geometry and a run take them as
SUMO does. Nets as users get them: an OSM extract through docs/sumo.md's netconvert recipe, a
netgenerate net, SUMO's own example nets (its OSM import of 503 crossings among them), and a tiny
hand-written net of every degenerate piece at a crossing."""

import shlex
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from chicken_traffic.sumo import backend, nets
from chicken_traffic.sumo.conflicts import build_conflict_map
from chicken_traffic.sumo.geometry import band_extent, zone_extent
from chicken_traffic.sumo.runner import Run, simulate
from chicken_traffic.sumo.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
WHEEL = backend.sumo_home()
OSM_EXTRACT = WHEEL / "tools" / "game" / "racing" / "spreewaldring.osm"
"""The one OpenStreetMap extract the eclipse-sumo wheel ships (the Spreewaldring and its roads)."""
OSM_IMPORT = WHEEL / "tools" / "game" / "DRT" / "osm.net.xml"
"""SUMO's own netconvert import of an OSM city extract (its source is not shipped): the net of the issue."""
RILSA = WHEEL / "tools" / "sumolib" / "scenario" / "scenarios" / "RiLSA1BothTLS" / "rilsa1both.net.xml"
"""A RiLSA example net: a signalised junction with four crossings, signals on its outer nodes."""

TINY_NET = """<net version="1.20" walkingareas="true">
    <location netOffset="0.00,0.00" convBoundary="-100.00,-30.00,100.00,30.00" origBoundary="-100.00,-30.00,100.00,30.00" projParameter="!"/>
    <edge id=":C_0" function="internal">
        <lane id=":C_0_0" index="0" disallow="pedestrian" speed="13.89" length="0.10" shape="0.00,1.60 0.00,1.60"/>
    </edge>
    <edge id=":C_1" function="internal">
        <lane id=":C_1_0" index="0" disallow="pedestrian" speed="13.89" length="4.00" shape="-2.00,-1.60 -2.00,-1.60 2.00,-1.60"/>
    </edge>
    <edge id=":C_c0" function="crossing" crossingEdges="CE EC">
        <lane id=":C_c0_0" index="0" allow="pedestrian" speed="2.78" length="6.40" width="4.00" shape="0.00,-3.20 0.00,-3.20 0.00,3.20"/>
    </edge>
    <edge id=":C_w0" function="walkingarea">
        <lane id=":C_w0_0" index="0" allow="pedestrian" speed="2.78" length="0.10" width="4.00" shape="0.00,3.20"/>
    </edge>
    <edge id=":C_w1" function="walkingarea">
        <lane id=":C_w1_0" index="0" allow="pedestrian" speed="2.78" length="0.10" width="4.00" shape="0.00,-3.20 0.00,-3.20"/>
    </edge>
    <edge id="CE" from="C" to="E" priority="-1">
        <lane id="CE_0" index="0" disallow="pedestrian" speed="13.89" length="98.00" shape="2.00,-1.60 100.00,-1.60"/>
    </edge>
    <edge id="CN" from="C" to="N" priority="-1">
        <lane id="CN_0" index="0" allow="pedestrian" speed="1.40" length="26.80" width="3.00" shape="0.00,3.20 0.00,30.00"/>
    </edge>
    <edge id="CW" from="C" to="W" priority="-1">
        <lane id="CW_0" index="0" disallow="pedestrian" speed="13.89" length="100.00" shape="0.00,1.60 -100.00,1.60"/>
    </edge>
    <edge id="EC" from="E" to="C" priority="-1">
        <lane id="EC_0" index="0" disallow="pedestrian" speed="13.89" length="100.00" shape="100.00,1.60 0.00,1.60"/>
    </edge>
    <edge id="SC" from="S" to="C" priority="-1">
        <lane id="SC_0" index="0" allow="pedestrian" speed="1.40" length="26.80" width="3.00" shape="0.00,-30.00 0.00,-3.20"/>
    </edge>
    <edge id="WC" from="W" to="C" priority="-1">
        <lane id="WC_0" index="0" disallow="pedestrian" speed="13.89" length="98.00" shape="-100.00,-1.60 -2.00,-1.60"/>
    </edge>
    <junction id="C" type="priority" x="0.00" y="0.00" incLanes="EC_0 SC_0 WC_0 :C_w1_0" intLanes=":C_0_0 :C_1_0 :C_c0_0"
              shape="-2.00,3.20 2.00,3.20 2.00,-3.20 -2.00,-3.20">
        <request index="0" response="100" foes="100" cont="0"/>
        <request index="1" response="100" foes="100" cont="0"/>
        <request index="2" response="000" foes="011" cont="0"/>
    </junction>
    <junction id="E" type="dead_end" x="100.00" y="0.00" incLanes="CE_0" intLanes="" shape="100.00,0.00 100.00,-3.20"/>
    <junction id="N" type="dead_end" x="0.00" y="30.00" incLanes="CN_0" intLanes="" shape="0.00,30.00"/>
    <junction id="S" type="dead_end" x="0.00" y="-30.00" incLanes="" intLanes=""/>
    <junction id="W" type="dead_end" x="-100.00" y="0.00" incLanes="CW_0" intLanes="" shape="-100.00,0.00 -100.00,3.20"/>
    <connection from="EC" to="CW" fromLane="0" toLane="0" via=":C_0_0" dir="s" state="m"/>
    <connection from="WC" to="CE" fromLane="0" toLane="0" via=":C_1_0" dir="s" state="m"/>
    <connection from=":C_0" to="CW" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_1" to="CE" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_c0" to=":C_w0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_w0" to="CN" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from=":C_w1" to=":C_c0" fromLane="0" toLane="0" dir="s" state="M"/>
    <connection from="SC" to=":C_w1" fromLane="0" toLane="0" dir="s" state="M"/>
</net>
"""
"""A street (two 1.6 m lanes either side of y = 0) over a zebra along x = 0 (6.4 m long, 4 m wide),
with the edge names of scenarios/crosswalk.toml. Westbound, the lane ends on the zebra's line and the
internal lane is 0.10 m long with both its points at one place, as netconvert writes it where two
lanes meet end to end; eastbound, the internal lane repeats its first point; so do the crossing and
one walking area, and the other walking area is one point."""


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("tiny") / "tiny.net.xml"
    path.write_text(TINY_NET)
    return path


def test_sumo_drives_and_walks_the_tiny_net(tiny, tmp_path):
    """SUMO itself loads the degenerate pieces and takes both cars and a person across."""
    routes = tmp_path / "tiny.rou.xml"
    routes.write_text('<routes><vehicle id="east" depart="0"><route edges="WC CE"/></vehicle>'
                      '<vehicle id="west" depart="0"><route edges="EC CW"/></vehicle>'
                      '<person id="walker" depart="0"><walk edges="SC CN"/></person></routes>')
    trips = tmp_path / "trips.xml"
    subprocess.run([backend.binary("sumo"), "-n", str(tiny), "-r", str(routes), "--end", "100", "--no-step-log",
                    "--tripinfo-output", str(trips)], check=True, capture_output=True, env=backend.environment())
    arrived = {e.get("id") for e in ET.parse(trips).getroot() if e.tag in ("tripinfo", "personinfo")}
    assert arrived == {"east", "west", "walker"}


def test_the_tiny_net_has_its_conflicts_where_they_are_drawn(tiny):
    """Eastbound the zebra's line (x = 0) is 2 m into the 4 m internal lane, so 98 + 2 m from the
    approach lane's start and 2 m before the exit lane's; westbound it is the end of the 100 m
    approach lane, the start of the zero-length internal lane and 0.10 m (its length) before the
    exit lane's start."""
    conflicts = build_conflict_map(tiny)
    offsets = {(table, key): [(c.crossing, round(c.offset, 9), c.point, c.direction) for c in found]
               for table, found_in in (("approach", conflicts.approach), ("internal", conflicts.internal), ("exit", conflicts.exit))
               for key, found in found_in.items()}
    east, west = ((0.0, -1.6), (1.0, 0.0)), ((0.0, 1.6), (-1.0, 0.0))
    assert offsets == {("approach", ("WC_0", "CE")): [(":C_c0", 100.0, *east)], ("internal", ":C_1_0"): [(":C_c0", 2.0, *east)],
                       ("exit", ("CE_0", "WC")): [(":C_c0", -2.0, *east)],
                       ("approach", ("EC_0", "CW")): [(":C_c0", 100.0, *west)], ("internal", ":C_0_0"): [(":C_c0", 0.0, *west)],
                       ("exit", ("CW_0", "EC")): [(":C_c0", -0.1, *west)]}
    assert conflicts.links == {":C_w1": [(":C_c0", ":C_w0", 6.4 + 0.1)], ":C_w0": [(":C_c0", ":C_w1", 6.4 + 0.1)]}


def test_the_bodies_extents_over_the_tiny_zebra_are_a_straight_crossing_s(tiny):
    """A 4.5 m by 1.8 m car straight over a 4 m wide zebra, a person of radius 0.25 m: the body meets
    the widened zebra from its front 2 + 0.25 m before the conflict point until its back is as far
    past it (2.25 + 4.5 m), and sweeps the zebra 0.9 + 0.25 m either side of the lane's centre line."""
    conflicts = build_conflict_map(tiny)
    for found in conflicts.approach.values():
        (conflict,) = found
        assert zone_extent(conflict.geometry, 4.5, 0.9, 0.25) == pytest.approx((2.25, 6.75), abs=2e-3)
        assert band_extent(conflict.geometry, 4.5, 0.9, 0.25) == pytest.approx((-1.15, 1.15), abs=2e-3)


def test_the_crosswalk_scenario_runs_on_the_tiny_net(tiny, tmp_path):
    scenario = load_scenario(ROOT / "scenarios" / "crosswalk.toml").with_overrides(net=str(tiny), duration_s=60)
    summary = simulate(scenario, "chicken", "chicken", tmp_path / "run", progress=False, decisions=False)
    assert summary["complete"] and summary["vehicles_departed"] > 0 and summary["pedestrians_departed"] > 0


def docs_recipe() -> list[str]:
    """docs/sumo.md's netconvert command for bringing a real city, as its arguments."""
    text = (ROOT / "docs" / "sumo.md").read_text()
    start = text.index("netconvert --osm-files extract.osm")
    return shlex.split(text[start:text.index("\n```", start)].replace("\\\n", " "))


def from_osm(build_dir: Path) -> Path:
    """The wheel's OSM extract through the docs' recipe, word for word but for the file names."""
    command = docs_recipe()
    target = build_dir / "osm.net.xml"
    command[command.index("extract.osm")], command[command.index("-o") + 1] = str(OSM_EXTRACT), str(target)
    subprocess.run([backend.binary("netconvert"), *command[1:]], check=True, capture_output=True, env=backend.environment())
    return target


def from_netgenerate(build_dir: Path) -> Path:
    """A spider net (5 arms, 3 rings) with guessed sidewalks and crossings: junctions at odd angles."""
    target = build_dir / "spider.net.xml"
    subprocess.run([backend.binary("netgenerate"), "--spider", "--spider.arm-number", "5", "--spider.circle-number", "3",
                    "--sidewalks.guess", "--crossings.guess", "--walkingareas", "-o", str(target)],
                   check=True, capture_output=True, env=backend.environment())
    return target


USER_NETS = {"osm extract": from_osm, "netgenerate": from_netgenerate, "sumo's osm import": lambda _: OSM_IMPORT,
             "rilsa": lambda _: RILSA}
CROSSINGS = {"osm extract": 2, "netgenerate": 4 * 5 * 3, "sumo's osm import": 503, "rilsa": 4}
"""Crossings of each net. The spider's: 2 x 5 x 3 roads (radial and ring), each with a crossing at
both ends (no junction of two arms, where netconvert would make one of two)."""


@pytest.fixture(scope="module")
def loaded(tmp_path_factory):
    """Each of USER_NETS, built once, and its conflict map: ``loaded(name) -> (net, conflicts)``."""
    build_dir, found = tmp_path_factory.mktemp("user_nets"), {}

    def load(name: str):
        if name not in found:
            net = USER_NETS[name](build_dir)
            found[name] = net, build_conflict_map(net)
        return found[name]
    return load


def test_sumo_s_own_nets_are_the_degenerate_ones():
    """The nets the loader refused before: internal lanes with all their points at one place."""
    at_one_place = {}
    for net in (OSM_IMPORT, RILSA):
        at_one_place[net] = {lane.get("id"): lane.get("shape") for edge in ET.parse(net).getroot().iter("edge")
                             if edge.get("function") == "internal" for lane in edge.iter("lane") if len(set(lane.get("shape").split())) == 1}
    assert at_one_place[OSM_IMPORT][":1906399893_0_0"] == "1855.52,1109.33 1855.52,1109.33"  # the lane of the issue
    assert len(at_one_place[RILSA]) == 8  # straight on through each of the four outer signals, both ways


@pytest.mark.parametrize("name", USER_NETS)
def test_the_net_loads_with_a_conflict_at_every_crossing_over_a_road(loaded, name):
    net, conflicts = loaded(name)
    assert net.read_text().count('function="crossing"') == len(conflicts.crossing_ids) == CROSSINGS[name]
    drivable = {e.getID() for e in conflicts.net.getEdges(withInternal=False) if e.allows("passenger")}
    over_roads = {c for c, crossed in nets.crossings(net).items() if drivable & set(crossed)}
    tabled = {c.crossing for table in (conflicts.approach, conflicts.internal, conflicts.exit) for found in table.values() for c in found}
    assert over_roads and over_roads <= tabled <= set(conflicts.crossing_ids)


@pytest.mark.parametrize("name", USER_NETS)
def test_a_minute_of_random_trips_runs_on_the_net(loaded, name, tmp_path):
    """scenarios/city.toml's random demand pointed at the net (the conflict map is the one loaded above)."""
    net, conflicts = loaded(name)
    scenario = load_scenario(ROOT / "scenarios" / "city.toml").with_overrides(net=str(net), duration_s=60)
    summary = Run(scenario, "chicken", "chicken", tmp_path / "run", progress=False, decisions=False, conflicts=conflicts).execute()
    assert summary["complete"] and summary["vehicles_departed"] > 0 and summary["pedestrians_departed"] > 0
