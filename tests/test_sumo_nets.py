"""Every net of sumo_nets/ builds from its plain-XML sources and has the crossings it should."""

import xml.etree.ElementTree as ET

import pytest

from chicken_traffic.errors import ChickenInputError
from chicken_traffic.sumo import nets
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


BAD_GEOMETRY = [
    # (lane or edge, attribute, value, the error's end)
    ("lane", "CE_0", "shape", "nan,nan 250.00,-1.60", "lane 'CE_0' has shape 'nan,nan 250.00,-1.60'; allowed: two or more finite x,y points separated by spaces"),
    ("lane", ":C_c0_0", "shape", "1.50,-3.20 inf,3.20", "lane ':C_c0_0' has shape '1.50,-3.20 inf,3.20'; allowed: two or more"),
    ("lane", ":C_c0_0", "shape", "1.50,-3.20", "lane ':C_c0_0' has shape '1.50,-3.20'; allowed: two or more finite x,y points"),
    ("lane", ":C_c0_0", "shape", "1.50,0.00 1.50,0.00,0", "lane ':C_c0_0' has shape '1.50,0.00 1.50,0.00,0'; allowed: two or more "
                                                          "finite x,y points separated by spaces, not all at one place"),
    ("lane", "CE_0", "length", "-5.00", "lane 'CE_0' has length '-5.00'; allowed: a finite number of metres >= 0"),
    ("lane", ":C_0_0", "length", "nan", "lane ':C_0_0' has length 'nan'; allowed: a finite number of metres >= 0"),
    ("lane", ":C_c0_0", "width", "nan", "lane ':C_c0_0' has width 'nan'; allowed: a finite number of metres > 0"),
    ("lane", ":C_c0_0", "width", "0", "lane ':C_c0_0' has width '0'; allowed: a finite number of metres > 0"),
    ("lane", "CE_0", "speed", "-3", "lane 'CE_0' has speed '-3'; allowed: a finite number of m/s > 0"),
    ("edge", "CE", "shape", "4.50,-1.60 x,0", "edge 'CE' has shape '4.50,-1.60 x,0'; allowed: two or more finite x,y points"),
    ("junction", "E", "shape", "250.00,nan", "junction 'E' has shape '250.00,nan'; allowed: finite x,y points separated by spaces"),
]


@pytest.mark.parametrize("tag, element_id, attribute, value, message", BAD_GEOMETRY,
                         ids=[f"{case[1]} {case[2]} {case[3]}" for case in BAD_GEOMETRY])
def test_a_net_with_impossible_geometry_is_one_error_naming_the_file_the_id_and_what_is_allowed(tmp_path, built, tag, element_id,
                                                                                                  attribute, value, message):
    tree = ET.parse(built["crosswalk"])
    (element,) = [e for e in tree.getroot().iter(tag) if e.get("id") == element_id]
    element.set(attribute, value)
    bad = tmp_path / "bad.net.xml"
    tree.write(bad)
    with pytest.raises(ChickenInputError) as error:
        build_conflict_map(bad)
    assert str(error.value).startswith(f"net file {bad}: {message}")


def test_the_shipped_nets_have_sound_geometry(built):
    for path in built.values():
        nets.check_geometry(ET.parse(path).getroot(), path)  # the check is not stricter than netconvert's own output
