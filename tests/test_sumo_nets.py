"""Every net of sumo_nets/ builds from its plain-XML sources and has the crossings it should."""

import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from chicken_traffic.errors import ChickenInputError
from chicken_traffic.sumo import backend, nets
from chicken_traffic.sumo.conflicts import build_conflict_map


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    cache = tmp_path_factory.mktemp("nets")
    return {name: nets.build_net(name, cache_dir=cache) for name in nets.NETS}


def test_every_net_builds_from_its_sources_with_its_crossings(built):
    pod, crosswalk, grid = (nets.crossings(built[name]) for name in ("openpodcar", "crosswalk", "grid"))
    assert pod == {":C_c0": ["CE"]}  # one crossing over the pod's road
    assert crosswalk == {":C_c0": ["CE", "EC"]}  # one zebra over both directions of the street
    # a crossing on every arm of an N x N grid (4 N (N - 1) arms) but one at each of the 4 corners,
    # which netconvert gives a single crossing: the 7x7 grid and the 20x20 one built the same way
    assert len(grid) == 4 * 7 * 6 - 4 == 164
    assert len(nets.crossings(built["grid20"])) == 4 * 20 * 19 - 4
    root = ET.parse(built["grid"]).getroot()
    sidewalks = [lane for edge in root.iter("edge") if not edge.get("function") for lane in edge.iter("lane")
                 if lane.get("allow") == "pedestrian"]
    assert len(sidewalks) == sum(1 for edge in root.iter("edge") if not edge.get("function"))  # one sidewalk per road edge


def test_pod_net_has_the_pods_speed_limit_and_an_orthogonal_conflict(built):
    conflicts = build_conflict_map(built["openpodcar"])
    (conflict,) = conflicts.approach[("WC_0", "CE")]
    lanes = {lane.get("id"): lane for lane in ET.parse(built["openpodcar"]).getroot().iter("lane")}
    assert float(lanes["WC_0"].get("speed")) == pytest.approx(0.2)
    crossing = [tuple(map(float, p.split(","))) for p in lanes[":C_c0_0"].get("shape").split()]
    assert crossing[0][0] == crossing[1][0]  # the crossing runs north-south, the road east-west
    assert conflict.point[0] == pytest.approx(crossing[0][0])


def test_builds_are_cached_by_source_content(tmp_path, built):
    for suffix in ("nod", "edg", "con"):
        (tmp_path / f"mini.{suffix}.xml").write_text((nets.SOURCES_DIR / f"crosswalk.{suffix}.xml").read_text())
    first = nets.build_net("mini", sources_dir=tmp_path)
    stamp = first.stat().st_mtime_ns
    assert nets.build_net("mini", sources_dir=tmp_path) == first and first.stat().st_mtime_ns == stamp
    (tmp_path / "mini.edg.xml").write_text((tmp_path / "mini.edg.xml").read_text().replace('speed="13.89"', 'speed="8.33"'))
    assert nets.build_net("mini", sources_dir=tmp_path) != first


def test_a_net_without_crossings_is_refused(tmp_path):
    (tmp_path / "plain.nod.xml").write_text('<nodes><node id="A" x="0" y="0"/><node id="B" x="100" y="0"/></nodes>')
    (tmp_path / "plain.edg.xml").write_text('<edges><edge id="AB" from="A" to="B" numLanes="1"/></edges>')
    net = nets.build_net("plain", sources_dir=tmp_path)
    with pytest.raises(ChickenInputError, match="no pedestrian crossings"):
        build_conflict_map(net)


def test_broken_sources_and_files_give_one_clear_error(tmp_path):
    (tmp_path / "broken.nod.xml").write_text("<nodes><node id='A' x='0'/></nodes>")
    (tmp_path / "broken.edg.xml").write_text("<edges><edge id='AB' from='A' to='B'/></edges>")
    with pytest.raises(ChickenInputError, match="building net 'broken' failed"):
        nets.build_net("broken", sources_dir=tmp_path)
    with pytest.raises(ChickenInputError, match="no sources"):
        nets.build_net("nothing", sources_dir=tmp_path)
    garbage = tmp_path / "garbage.net.xml"
    garbage.write_text("this is not xml")
    with pytest.raises(ChickenInputError, match="not readable SUMO XML"):
        nets.crossings(garbage)
    with pytest.raises(ChickenInputError, match="does not exist"):
        nets.resolve_net(str(tmp_path / "missing.net.xml"))
    with pytest.raises(ChickenInputError, match="neither a known net"):
        nets.resolve_net("atlantis")


def edited(net: Path, tag: str, element_id: str, attribute: str, value: str | None, out: Path) -> Path:
    """A copy of ``net`` with one attribute of one element set (None: removed), written to ``out``."""
    tree = ET.parse(net)
    (element,) = [e for e in tree.getroot().iter(tag) if e.get("id") == element_id]
    if value is None:
        del element.attrib[attribute]
    else:
        element.set(attribute, value)
    tree.write(out)
    return out


def sumo_loads(nets_to_load: list[Path]) -> list[bool]:
    """Whether the wheel's sumo loads each net, all started at once. Without schema validation (which
    SUMO never applies to a net anyway) a start is 0.05 s, not 0.15 s."""
    command = [backend.binary("sumo"), "--end", "0", "--no-step-log", "--xml-validation", "never", "-n"]
    runs = [subprocess.Popen([*command, str(net)], env=backend.environment(),
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for net in nets_to_load]
    return [run.wait() == 0 for run in runs]


REFUSED = [
    # (element, id, attribute, value (None: removed), the error's start after the file, the wheel's sumo refuses it too)
    ("lane", "CE_0", "shape", "nan,nan 250.00,-1.60",
     "lane 'CE_0' has shape 'nan,nan 250.00,-1.60'; allowed: two or more finite x,y points separated by spaces", False),
    ("lane", ":C_c0_0", "shape", "1.50,-3.20 inf,3.20", "lane ':C_c0_0' has shape '1.50,-3.20 inf,3.20'; allowed: two or more", False),
    ("lane", ":C_c0_0", "shape", "1.50,-3.20", "lane ':C_c0_0' has shape '1.50,-3.20'; allowed: two or more finite x,y points", True),
    ("lane", "CE_0", "shape", "4.50,-1.60 x,0", "lane 'CE_0' has shape '4.50,-1.60 x,0'; allowed: two or more finite x,y points", True),
    ("lane", "CE_0", "shape", "4.50,-1.60,0,1 250.00,-1.60", "lane 'CE_0' has shape '4.50,-1.60,0,1 250.00,-1.60'; allowed: two", True),
    ("lane", "CE_0", "shape", None, "lane 'CE_0' has no shape; allowed: two or more finite x,y points separated by spaces", True),
    ("lane", ":C_w0_0", "shape", "", "lane ':C_w0_0' has shape ''; allowed: one or more finite x,y points separated by spaces", True),
    ("lane", "CE_0", "length", "-5.00", "lane 'CE_0' has length '-5.00'; allowed: a finite number of metres >= 0", False),
    ("lane", ":C_0_0", "length", "nan", "lane ':C_0_0' has length 'nan'; allowed: a finite number of metres >= 0", True),
    ("lane", "CE_0", "length", None, "lane 'CE_0' has no length; allowed: a finite number of metres >= 0", True),
    ("lane", ":C_c0_0", "width", "nan", "lane ':C_c0_0' has width 'nan'; allowed: a finite number of metres >= 0", False),
    ("lane", ":C_c0_0", "width", "-1", "lane ':C_c0_0' has width '-1'; allowed: a finite number of metres >= 0", False),
    ("lane", "CE_0", "speed", "-3", "lane 'CE_0' has speed '-3'; allowed: a finite number of m/s >= 0", False),
    ("lane", "CE_0", "speed", "inf", "lane 'CE_0' has speed 'inf'; allowed: a finite number of m/s >= 0", False),
    ("edge", "CE", "shape", "4.50,-1.60 x,0", "edge 'CE' has shape '4.50,-1.60 x,0'; allowed: finite x,y points separated by spaces", False),
    ("junction", "E", "shape", "250.00,nan", "junction 'E' has shape '250.00,nan'; allowed: finite x,y points separated by spaces", False),
    ("junction", "C", "x", "nan", "junction 'C' has x 'nan'; allowed: a finite number of metres", False),
]
"""What the loader refuses: what SUMO refuses, and what has no geometry (NaN, infinite, negative,
not a number), which SUMO loads. SUMO ignores an edge's shape; sumolib cannot read ``x`` in it."""

ACCEPTED = [
    # (element, id, attribute, value, conflicts on the two approaches): each loaded by the wheel's sumo;
    # the first six were refused before
    ("lane", ":C_0_0", "shape", "4.50,1.60 4.50,1.60", 1),  # an internal lane of zero length, as netconvert writes them; here
    # at the east end of its 6 m, so no piece of the westbound path is over the zebra (SUMO's car jumps it too)
    ("lane", ":C_c0_0", "shape", "1.50,0.00 1.50,0.00,0", 0),  # a crossing of zero length, which no path crosses
    ("lane", ":C_w0_0", "shape", "0.00,4.70", 2),  # a walking area of one point
    ("edge", "CE", "shape", "4.50,-1.60", 2),  # an edge's own shape, which SUMO ignores, of one point
    ("lane", ":C_c0_0", "width", "0", 2),
    ("lane", "CE_0", "speed", "0", 2),
    ("lane", "CE_0", "shape", "4.50,-1.60 4.50,-1.60 250.00,-1.60", 2),  # a repeated point
    ("lane", "CE_0", "shape", "4.50,-1.60,0 250.00,-1.60,1", 2),
    ("lane", ":C_0_0", "length", "0", 2),
    ("junction", "E", "shape", "", 2),
]


def case_id(case: tuple) -> str:
    return f"{case[1]} {case[2]} {case[3]}"


@pytest.mark.parametrize("tag, element_id, attribute, value, message", [case[:5] for case in REFUSED], ids=map(case_id, REFUSED))
def test_a_net_with_impossible_geometry_is_one_error_naming_the_file_the_id_and_what_is_allowed(tmp_path, built, tag, element_id,
                                                                                                  attribute, value, message):
    bad = edited(built["crosswalk"], tag, element_id, attribute, value, tmp_path / "bad.net.xml")
    with pytest.raises(ChickenInputError) as error:
        build_conflict_map(bad)
    assert str(error.value).startswith(f"net file {bad}: {message}")


@pytest.mark.parametrize("tag, element_id, attribute, value, found", ACCEPTED, ids=map(case_id, ACCEPTED))
def test_what_sumo_loads_loads_with_its_conflicts(tmp_path, built, tag, element_id, attribute, value, found):
    net = edited(built["crosswalk"], tag, element_id, attribute, value, tmp_path / "odd.net.xml")
    assert sum(map(len, build_conflict_map(net).approach.values())) == found


def test_the_wheel_s_sumo_loads_what_is_accepted_and_refuses_what_it_is_said_to(tmp_path, built):
    """The two lists above, measured: SUMO loads every accepted net and refuses the refused ones it is
    said to (the rest it loads: NaN and negative numbers run on in SUMO as wrong distances)."""
    cases = [(case[:4], case[5]) for case in REFUSED] + [(case[:4], False) for case in ACCEPTED]
    paths = [edited(built["crosswalk"], *edit, tmp_path / f"{i}.net.xml") for i, (edit, _) in enumerate(cases)]
    assert sumo_loads(paths) == [not refuses for _, refuses in cases]


def test_the_shipped_nets_have_sound_geometry(built):
    for path in built.values():
        nets.check_geometry(ET.parse(path).getroot(), path)  # the check is not stricter than netconvert's own output
