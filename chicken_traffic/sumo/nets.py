"""The networks of ``sumo_nets/``: plain-XML sources built with the wheel's netconvert or netgenerate,
or an OpenStreetMap extract with its netconvert configuration (``.netccfg``), as a user brings a city.

Builds are cached in ``sumo_nets/build/`` under a key of the sources' bytes, the build options and
the SUMO version, so a changed source or a new SUMO rebuilds and an unchanged one never does.
"""

from __future__ import annotations

import hashlib
import math
import os
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

from chicken_traffic.errors import ChickenInputError
from chicken_traffic.sumo import backend

SOURCES_DIR = Path(__file__).resolve().parents[2] / "sumo_nets"
"""``sumo_nets/`` of the repository (plain-XML sources)."""

NETCONVERT_OPTIONS = ["--walkingareas", "--no-turnarounds", "--no-warnings", "--offset.disable-normalization"]
NETGENERATE_OPTIONS = ["--no-warnings"]
CONFIGURED_OPTIONS = ["--no-warnings"]
"""For a ``.netccfg``: its own settings hold everything else."""

NETS = {
    "openpodcar": "the paper's experiment: one orthogonal crossing, pod limited to 0.2 m/s",
    "crosswalk": "an urban two-way street with a mid-block zebra crossing, 50 km/h",
    "grid": "a 7x7 city grid, 100 m blocks, sidewalks and a crossing on every arm",
    "grid20": "a 20x20 city grid built the same way (1,520 crossings): the city-scale benchmark",
    "city": "a hand-written OSM extract through netconvert: a curved two-lane street, signals, a zebra, a one-way lane",
}
"""Every net of ``sumo_nets/`` and what it is."""


def source_files(name: str, sources_dir: Path = SOURCES_DIR) -> list[Path]:
    """The sources of net ``name``: ``.nod/.edg/.con.xml``, one ``.netgcfg``, or a ``.netccfg`` and
    the input files it names (an ``.osm`` extract)."""
    files = [sources_dir / f"{name}.{kind}.xml" for kind in ("nod", "edg", "con")]
    generated, configured = sources_dir / f"{name}.netgcfg", sources_dir / f"{name}.netccfg"
    if generated.exists():
        return [generated]
    if configured.exists():
        return [configured, *_configured_inputs(configured)]
    present = [path for path in files if path.exists()]
    if not present or not files[0].exists() or not files[1].exists():
        raise ChickenInputError(f"net {name!r} has no sources in {sources_dir}; known nets: {', '.join(NETS)}")
    return present


def _configured_inputs(config: Path) -> list[Path]:
    """The input files a netconvert configuration names (relative to it), each of which must exist."""
    try:
        root = ET.parse(config).getroot()
    except ET.ParseError as exc:
        raise ChickenInputError(f"netconvert configuration {config} is not readable XML: {exc}") from None
    inputs = [config.parent / value for element in root.iter() if element.tag.endswith("-files") and element.get("value")
              for value in element.get("value").split(",")]
    missing = [str(path) for path in inputs if not path.is_file()]
    if not inputs or missing:
        raise ChickenInputError(f"netconvert configuration {config} names no input files or missing ones: {', '.join(missing) or 'none'}")
    return inputs


def build_net(name: str, sources_dir: Path = SOURCES_DIR, cache_dir: Path | None = None) -> Path:
    """Build net ``name`` from its sources (or reuse the cached build); returns the ``.net.xml`` path."""
    sources = source_files(name, sources_dir)
    key = hashlib.sha256(backend.version().encode())
    for path in sources:
        key.update(path.name.encode() + b"\0" + path.read_bytes())
    key.update(" ".join(NETCONVERT_OPTIONS + NETGENERATE_OPTIONS + CONFIGURED_OPTIONS).encode())
    cache_dir = cache_dir or sources_dir / "build"
    target = cache_dir / f"{name}-{key.hexdigest()[:12]}.net.xml"
    if target.exists():
        return target
    cache_dir.mkdir(parents=True, exist_ok=True)
    partial = target.with_suffix(f".{os.getpid()}.tmp")
    if sources[0].suffix == ".netgcfg":
        command = [backend.binary("netgenerate"), "-c", str(sources[0]), *NETGENERATE_OPTIONS]
    elif sources[0].suffix == ".netccfg":
        command = [backend.binary("netconvert"), "-c", str(sources[0]), *CONFIGURED_OPTIONS]
    else:
        flags = {".nod.xml": "-n", ".edg.xml": "-e", ".con.xml": "-x"}
        command = [backend.binary("netconvert"), *NETCONVERT_OPTIONS]
        for path in sources:
            command += [flags["." + ".".join(path.name.split(".")[-2:])], str(path)]
    result = subprocess.run([*command, "-o", str(partial)], capture_output=True, text=True, env=backend.environment())
    if result.returncode != 0:
        partial.unlink(missing_ok=True)
        message = (result.stderr.strip() or result.stdout.strip()).splitlines()
        raise ChickenInputError(f"building net {name!r} failed: {message[-1] if message else 'no output'}")
    partial.replace(target)  # atomic: parallel builders never see a half-written net
    return target


SUMO_PREFIX = "sumo:"
"""A net named ``sumo:RELATIVE/PATH.net.xml`` lies inside SUMO's installation (SUMO_HOME): one of the
example nets the wheel ships, such as ``sumo:tools/game/DRT/osm.net.xml`` (an OSM import)."""


def resolve_net(net: str, sources_dir: Path = SOURCES_DIR) -> Path:
    """A net name of ``sumo_nets/`` (built on demand), a ``sumo:`` path inside SUMO's installation
    (:data:`SUMO_PREFIX`) or a path to an existing ``.net.xml``."""
    if net in NETS or any((sources_dir / f"{net}{suffix}").exists() for suffix in (".nod.xml", ".netgcfg", ".netccfg")):
        return build_net(net, sources_dir)
    path = backend.sumo_home() / net[len(SUMO_PREFIX):] if net.startswith(SUMO_PREFIX) else Path(net)
    if path.suffixes[-2:] != [".net", ".xml"]:
        raise ChickenInputError(f"net {net!r} is neither a known net ({', '.join(NETS)}) nor a .net.xml file")
    if not path.is_file():
        raise ChickenInputError(f"net file {path} does not exist")
    return path


def crossings(net_path: Path) -> dict[str, list[str]]:
    """Every pedestrian crossing of the net: crossing edge id -> the road edges it crosses.

    Raises ChickenInputError when the file is not a SUMO network.
    """
    try:
        root = ET.parse(net_path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise ChickenInputError(f"net file {net_path} is not readable SUMO XML: {exc}") from None
    if root.tag != "net":
        raise ChickenInputError(f"net file {net_path} is not a SUMO network (root element <{root.tag}>, expected <net>)")
    check_geometry(root, net_path)
    return {
        edge.get("id"): edge.get("crossingEdges", "").split()
        for edge in root.iter("edge")
        if edge.get("function") == "crossing"
    }


def _given(name: str, value: str | None) -> str:
    """How an error names an attribute's value: quoted (its first 60 characters), or its absence."""
    return f"no {name}" if value is None else f"{name} {value[:60]!r}"


def _finite_number(text: str | None) -> bool:
    try:
        return math.isfinite(float(text))
    except (TypeError, ValueError):
        return False


NUMBERS = {
    "lane": [("length", "metres", True, True), ("speed", "m/s", True, True), ("width", "metres", False, True)],
    "junction": [("x", "metres", True, False), ("y", "metres", True, False), ("z", "metres", False, False)],
}
"""The numbers of a lane and of a junction: (attribute, unit, must be given, must be >= 0)."""

LEAST_POINTS = {"lane": 2, "walkingarea": 1, "edge": 0, "junction": 0}
"""How many points a shape needs: SUMO refuses a lane of fewer than two (a walking area, a polygon,
of none) and ignores an edge's or a junction's."""


def check_geometry(root: ET.Element, net_path: Path) -> None:
    """Refuse what SUMO refuses and what has no geometry to measure along; load everything else.

    The wheel's sumo (every case checked against it by tests/test_sumo_nets.py) refuses a lane without its length, speed or shape, a NaN length
    or speed, a lane shape of fewer than two points (a walking area's: of none), a point that is not
    two or three numbers, a junction without ``x`` or ``y``. It loads NaN or infinite coordinates and
    negative lengths, speeds and widths, which would run on here as wrong distances: refused too. It
    loads internal lanes of zero length (all their points at one place), which netconvert writes into
    real nets, repeated points, and a zero width or speed: loaded."""
    for edge in root.iter("edge"):
        _check_element(edge, "edge", net_path)
        for lane in edge.iter("lane"):
            _check_element(lane, "walkingarea" if edge.get("function") == "walkingarea" else "lane", net_path)
    for junction in root.iter("junction"):
        _check_element(junction, "junction", net_path)


def _check_element(element: ET.Element, kind: str, net_path: Path) -> None:
    """One element's numbers (:data:`NUMBERS`) and shape (:data:`LEAST_POINTS`)."""
    what = f"net file {net_path}: {element.tag} {element.get('id')!r}"
    for name, unit, required, non_negative in NUMBERS.get(element.tag, ()):
        value = element.get(name)
        if value is None and not required:
            continue
        if not _finite_number(value) or (non_negative and float(value) < 0):
            raise ChickenInputError(f"{what} has {_given(name, value)}; allowed: a finite number of {unit}{' >= 0' if non_negative else ''}")
    shape, least = element.get("shape"), LEAST_POINTS[kind]
    points = [point.split(",") for point in (shape or "").split()]
    if len(points) < least or not all(len(p) in (2, 3) and all(_finite_number(v) for v in p) for p in points):
        count = {2: "two or more ", 1: "one or more ", 0: ""}[least]
        raise ChickenInputError(f"{what} has {_given('shape', shape)}; allowed: {count}finite x,y points separated by spaces")
