"""A baseline is only a baseline if the runner does not touch it: ``sumo-default`` runs through the
runner equal plain ``sumo`` (the wheel's binary, its own process) on the same routes file."""

import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from chicken_traffic.sumo import backend
from chicken_traffic.sumo.nets import resolve_net
from chicken_traffic.sumo.runner import simulate, sumo_command
from chicken_traffic.sumo.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def elements(path: Path, tag: str) -> list[dict[str, str]]:
    """Every ``tag`` element's attributes (and its children's), in file order."""
    return [{**element.attrib, "children": [child.attrib for child in element]} for element in ET.parse(path).getroot().iter(tag)]


def plain_sumo(scenario, routes: Path, out: Path) -> None:
    out.mkdir()
    command = sumo_command(resolve_net(scenario["net"]), routes, out, scenario, gui=False)
    subprocess.run(command, check=True, capture_output=True, env=backend.environment(), timeout=300)


@pytest.mark.parametrize("name, overrides, pedestrians", [
    # SUMO's pedestrians on a priority zebra: vehicles must yield; many conflicts a step at 800/h
    ("crosswalk", {"duration_s": 300.0, "pedestrians.per_hour": 800.0}, "assertive"),
    # random trips over a city grid with traffic lights and crossings without priority
    ("grid", {"duration_s": 60.0}, "sumo-default"),
    # the OSM test city: signals whose state the runner reads each step, priority junctions, multi-lane roads
    ("city", {"duration_s": 300.0}, "sumo-default"),
    # SUMO's own OSM import, as the wheel ships it (503 crossings)
    ("sumo_osm", {"duration_s": 180.0}, "assertive"),
])
def test_sumo_default_through_the_runner_is_plain_sumo(tmp_path, name, overrides, pedestrians):
    scenario = load_scenario(SCENARIOS / f"{name}.toml").with_overrides(**overrides)
    summary = simulate(scenario, "sumo-default", pedestrians, tmp_path / "runner", progress=False, decisions=False)
    plain_sumo(scenario, tmp_path / "runner" / "routes.rou.xml", tmp_path / "plain")
    trips = elements(tmp_path / "runner" / "tripinfo.xml", "tripinfo")
    assert len(trips) > 20 and summary["interactions"] > 10  # a test of something: traffic met pedestrians
    assert trips == elements(tmp_path / "plain" / "tripinfo.xml", "tripinfo")  # same trips, same time losses
    assert elements(tmp_path / "runner" / "tripinfo.xml", "personinfo") == elements(tmp_path / "plain" / "tripinfo.xml", "personinfo")
    assert elements(tmp_path / "runner" / "collisions.xml", "collision") == elements(tmp_path / "plain" / "collisions.xml", "collision")


def test_sumo_default_vehicles_yield_on_the_zebra(tmp_path):
    """SUMO's own vehicles never hit a pedestrian on a priority zebra: the reference the others face."""
    scenario = load_scenario(SCENARIOS / "crosswalk.toml").with_overrides(duration_s=300.0, **{"pedestrians.per_hour": 800.0})
    summary = simulate(scenario, "sumo-default", "assertive", tmp_path, progress=False, decisions=False)
    assert summary["interactions"] > 50 and summary["collisions_sumo"] == 0 and summary["collisions_geometric"] == 0


def test_compressed_outputs_hold_the_same_run(tmp_path):
    """A study's runs write gzipped files (SUMO reads and writes .gz itself): the same trips and interactions."""
    import gzip

    scenario = load_scenario(SCENARIOS / "crosswalk.toml").with_overrides(duration_s=120.0)
    plain = simulate(scenario, "chicken", "chicken", tmp_path / "plain", progress=False)
    packed = simulate(scenario, "chicken", "chicken", tmp_path / "packed", progress=False, compressed=True)
    same = lambda summary: {k: v for k, v in summary.items() if not k.startswith("wall_seconds")}  # the clock's, per phase too
    assert same(plain) == same(packed)
    for name in ("interactions.csv", "agents.csv", "decisions.csv", "routes.rou.xml"):
        with gzip.open(tmp_path / "packed" / f"{name}.gz", "rt") as handle:
            assert handle.read() == (tmp_path / "plain" / name).read_text()
    with gzip.open(tmp_path / "packed" / "tripinfo.xml.gz", "rt") as handle:
        assert [t.attrib for t in ET.fromstring(handle.read()).iter("tripinfo")] == \
               [t.attrib for t in ET.parse(tmp_path / "plain" / "tripinfo.xml").getroot().iter("tripinfo")]


def test_writing_the_cars_still_waiting_to_enter_changes_no_traffic(tmp_path):
    """--tripinfo-output.write-undeparted only adds rows (depart -1) at the end: the same trips and contacts without it."""
    scenario = load_scenario(SCENARIOS / "crosswalk.toml").with_overrides(
        duration_s=120.0, **{"vehicles.per_hour": 3000.0, "pedestrians.per_hour": 5000.0})
    simulate(scenario, "sumo-default", "assertive", tmp_path / "runner", progress=False, decisions=False)
    routes, net = tmp_path / "runner" / "routes.rou.xml", resolve_net(scenario["net"])
    command = sumo_command(net, routes, tmp_path / "without", scenario, gui=False)
    at = command.index("--tripinfo-output.write-undeparted")
    (tmp_path / "without").mkdir()
    subprocess.run(command[:at] + command[at + 2:], check=True, capture_output=True, env=backend.environment(), timeout=300)
    trips = elements(tmp_path / "runner" / "tripinfo.xml", "tripinfo")
    waiting = [trip for trip in trips if trip["depart"] == "-1"]
    assert len(waiting) > 10  # the option wrote something here
    assert [trip for trip in trips if trip["depart"] != "-1"] == elements(tmp_path / "without" / "tripinfo.xml", "tripinfo")
    for file, tag in (("tripinfo.xml", "personinfo"), ("collisions.xml", "collision")):
        assert elements(tmp_path / "runner" / file, tag) == elements(tmp_path / "without" / file, tag)


def test_the_runner_and_plain_sumo_are_one_sumo_release():
    """libsumo (the runner) and the eclipse-sumo wheel (plain `sumo`, netconvert) report the same release:
    else the baseline check compares two simulators."""
    import libsumo

    printed = subprocess.run([backend.binary("sumo"), "--version"], capture_output=True, text=True, env=backend.environment()).stdout
    assert libsumo.getVersion()[1] == f"SUMO {backend.version()}" and printed.splitlines()[0].endswith(f" {backend.version()}")
