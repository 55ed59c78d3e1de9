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


def resolve_net(net: str, sources_dir: Path = SOURCES_DIR) -> Path:
    """A net name of ``sumo_nets/`` (built on demand) or a path to an existing ``.net.xml``."""
    if net in NETS or any((sources_dir / f"{net}{suffix}").exists() for suffix in (".nod.xml", ".netgcfg", ".netccfg")):
        return build_net(net, sources_dir)
    path = Path(net)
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


def _finite_number(text: str) -> bool:
    try:
        return math.isfinite(float(text))
    except ValueError:
        return False


LANE_NUMBERS = [("length", "metres", False, True), ("speed", "m/s", True, True), ("width", "metres", True, False)]
"""A lane's numbers: (attribute, unit, must be > 0 (else >= 0), must be given)."""


def check_geometry(root: ET.Element, net_path: Path) -> None:
    """Every lane's numbers (:data:`LANE_NUMBERS`) are finite and in range; every ``shape`` (of a lane,
    edge or junction) is finite ``x,y[,z]`` points, a lane's or an edge's at two places at least. NaN,
    a negative length, a crossing of no width or a path of no length would otherwise run on as wrong
    distances or fail deep inside the conflict geometry."""
    for element in root.iter():
        if element.tag not in ("lane", "edge", "junction"):
            continue
        what = f"net file {net_path}: {element.tag} {element.get('id')!r}"
        for name, unit, positive, required in LANE_NUMBERS if element.tag == "lane" else ():
            value = element.get(name)
            if value is None and not required:
                continue
            if value is None or not _finite_number(value) or float(value) < 0 or (positive and float(value) == 0):
                raise ChickenInputError(f"{what} has {name} {value!r}; allowed: a finite number of {unit} {'> 0' if positive else '>= 0'}")
        shape = element.get("shape")
        if element.tag != "lane" and not (shape or "").strip():  # optional for edges and junctions
            continue
        points = [point.split(",") for point in (shape or "").split()]
        finite = all(len(p) in (2, 3) and all(_finite_number(v) for v in p) for p in points)
        if element.tag == "junction" and not finite:
            raise ChickenInputError(f"{what} has shape {shape[:60]!r}; allowed: finite x,y points separated by spaces")
        places = {tuple(float(v) for v in p[:2]) for p in points} if finite else set()
        if element.tag != "junction" and len(places) < 2:  # a path of no length has no direction to measure along
            raise ChickenInputError(f"{what} has shape {(shape or '')[:60]!r}; allowed: two or more finite x,y points "
                                    "separated by spaces, not all at one place")
