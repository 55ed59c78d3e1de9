"""Issue 14: vehicle_io as a ROS 2 package (package.xml, CMakeLists.txt, the launch file), checked without ROS.

ROS 2 cannot be installed here, so nothing runs colcon or ``ros2 launch``. package.xml is checked against REP 149's
format 3 (the rules of its XSD, ``package_format3.xsd``, written out below: the elements, their order and counts, the
patterns of name, version and e-mail); the launch file is read with ``ast``: it imports only launch and launch_ros,
and the files and topics it names exist here and are the node's.
"""

from __future__ import annotations

import ast
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

pytest.importorskip("cyclonedds")

from vehicle_io.config import default_config  # noqa: E402
from vehicle_io.core import ModulatorCore  # noqa: E402
from vehicle_io.messages import ros_type_name  # noqa: E402
from vehicle_io.node import OUTPUTS  # noqa: E402

PACKAGE = Path(__file__).resolve().parents[1] / "vehicle_io"
LAUNCH = PACKAGE / "launch" / "pod_chicken.launch.py"

DEPENDENCIES = ("build_depend", "build_export_depend", "buildtool_depend", "buildtool_export_depend", "exec_depend", "depend",
                "doc_depend", "test_depend", "conflict", "replace")
FORMAT3_ORDER = re.compile(r"name version description (maintainer )+(license )+(url )*(author )*(dependency )*(group_depend )*"
                           r"(member_of_group )*(export )?")
"""package_format3.xsd's sequence, one token per child element (any dependency kind is one choice of the XSD)."""
NAME = re.compile(r"[a-z](_?[a-z0-9]+)*")
VERSION = re.compile(r"(0|[1-9][0-9]*)(\.(0|[1-9][0-9]*)){2}")
EMAIL = re.compile(r"[-a-zA-Z0-9_%+]+(\.[-a-zA-Z0-9_%+]+)*@[-a-zA-Z0-9%]+(\.[-a-zA-Z0-9%]+)*\.[a-zA-Z]{2,}")
VERSION_LIMIT = re.compile(r"(0|[1-9][0-9]*)(\.(0|[1-9][0-9]*)){0,2}")


def format3_problems(path: Path) -> list[str]:
    """What in the package.xml at ``path`` breaks REP 149 format 3 (empty: nothing)."""
    root = ET.parse(path).getroot()
    problems = []
    if root.tag != "package" or root.get("format") != "3":
        problems.append(f"the root must be <package format=\"3\">, got <{root.tag} format={root.get('format')!r}>")
    tokens = "".join(f"{'dependency' if child.tag in DEPENDENCIES else child.tag} " for child in root)
    if not FORMAT3_ORDER.fullmatch(tokens):
        problems.append(f"elements out of format 3's order or count: {tokens.strip()}")
    texts = {child.tag: (child.text or "").strip() for child in root}
    if not NAME.fullmatch(texts.get("name", "")):
        problems.append(f"name {texts.get('name')!r}: lower-case letters, digits, single underscores, a letter first")
    if not VERSION.fullmatch(texts.get("version", "")):
        problems.append(f"version {texts.get('version')!r} is not X.Y.Z without leading zeroes")
    for child in root:
        if child.tag == "maintainer" and not EMAIL.fullmatch(child.get("email", "")):
            problems.append(f"maintainer {child.text!r} needs a valid email attribute, got {child.get('email')!r}")
        if child.tag in ("license", "description", "maintainer", *DEPENDENCIES) and not (child.text or "").strip():
            problems.append(f"<{child.tag}> is empty")
        for attribute in ("version_lt", "version_lte", "version_eq", "version_gte", "version_gt"):
            if child.tag in DEPENDENCIES and attribute in child.attrib and not VERSION_LIMIT.fullmatch(child.get(attribute)):
                problems.append(f"<{child.tag}> {attribute}={child.get(attribute)!r} is no version limit")
    return problems


def test_package_xml_is_rep_149_format_3():
    assert format3_problems(PACKAGE / "package.xml") == []


@pytest.mark.parametrize(("broken", "named"), [
    ("<package format=\"2\"><name>a</name><version>1.0.0</version><description>d</description>"
     "<maintainer email=\"a@b.org\">m</maintainer><license>MIT</license></package>", "format"),
    ("<package format=\"3\"><version>1.0.0</version><name>a</name><description>d</description>"
     "<maintainer email=\"a@b.org\">m</maintainer><license>MIT</license></package>", "order"),
    ("<package format=\"3\"><name>a</name><version>1.0.0</version><description>d</description>"
     "<license>MIT</license></package>", "order"),
    ("<package format=\"3\"><name>a</name><version>1.0.0</version><description>d</description>"
     "<maintainer email=\"a@b.org\">m</maintainer><license>MIT</license><export/><exec_depend>x</exec_depend></package>", "order"),
    ("<package format=\"3\"><name>Vehicle__io</name><version>01.0.0</version><description>d</description>"
     "<maintainer email=\"nobody\">m</maintainer><license>MIT</license></package>", "name"),
])
def test_the_format_3_check_catches_what_the_schema_forbids(tmp_path, broken, named):
    """The check above is no rubber stamp: the root's format, a misplaced or missing element, a bad name."""
    path = tmp_path / "package.xml"
    path.write_text(broken)
    assert any(named in problem for problem in format3_problems(path)), format3_problems(path)


def message_packages() -> set[str]:
    """The ROS packages of every message type the node can subscribe or publish, under any pedestrian source."""
    types = set(OUTPUTS.values())
    for source in ("yolov8", "detections", "people"):
        config = default_config()
        config.update(pedestrian_source=source, speed_source="odometry")
        types |= {kind for kind, _ in ModulatorCore(config).inputs().values()}
    return {ros_type_name(kind).split("/")[0] for kind in types}


def test_package_xml_exec_depends_on_every_message_package_the_node_uses():
    root = ET.parse(PACKAGE / "package.xml").getroot()
    exec_depends = {child.text.strip() for child in root if child.tag in ("exec_depend", "depend")}
    needed = message_packages() | {"rclpy", "launch", "launch_ros", "pod2_bringup"}
    assert {"geometry_msgs", "nav_msgs", "std_msgs", "visualization_msgs", "diagnostic_msgs", "vision_msgs", "yolov8_msgs",
            "pod2_msgs"} <= needed, "the node's types, worked out from the node"
    assert needed <= exec_depends, needed - exec_depends


def launch_tree() -> ast.Module:
    return ast.parse(LAUNCH.read_text(), filename=str(LAUNCH))


def test_the_launch_file_imports_only_launch_and_launch_ros():
    imported = [alias.name for node in ast.walk(launch_tree()) if isinstance(node, ast.Import) for alias in node.names]
    imported += [node.module for node in ast.walk(launch_tree()) if isinstance(node, ast.ImportFrom)]
    assert imported and all(name.split(".")[0] in ("launch", "launch_ros") for name in imported), imported
    names = {alias.name for node in ast.walk(launch_tree()) if isinstance(node, ast.ImportFrom) for alias in node.names}
    assert names == {"LaunchDescription", "DeclareLaunchArgument", "ExecuteProcess", "IfCondition", "LaunchConfiguration",
                     "PathJoinSubstitution", "ThisLaunchFileDir", "Node"}
    assert any(isinstance(node, ast.FunctionDef) and node.name == "generate_launch_description" for node in launch_tree().body)


def calls(name: str) -> list[ast.Call]:
    return [node for node in ast.walk(launch_tree()) if isinstance(node, ast.Call) and getattr(node.func, "id", None) == name]


def test_the_launch_file_starts_the_node_with_pod_yaml_and_remaps_the_drivers_input():
    (config_path,) = calls("PathJoinSubstitution")
    parts = [ast.literal_eval(part) for part in config_path.args[0].elts[1:]]
    assert isinstance(config_path.args[0].elts[0], ast.Call) and config_path.args[0].elts[0].func.id == "ThisLaunchFileDir"
    pod_yaml = LAUNCH.parent.joinpath(*parts).resolve()
    assert pod_yaml == PACKAGE / "pod.yaml" and pod_yaml.exists()
    cmake = (PACKAGE / "CMakeLists.txt").read_text()
    assert "install(FILES pod.yaml DESTINATION share/${PROJECT_NAME})" in cmake and "install(DIRECTORY launch" in cmake, \
        "installed, pod.yaml is beside launch/ as in the source tree"

    (process,) = calls("ExecuteProcess")
    command = next(keyword.value for keyword in process.keywords if keyword.arg == "cmd")
    arguments = [str(pod_yaml) if isinstance(item, ast.Call) else ast.literal_eval(item) for item in command.elts]
    assert arguments[0] == "chicken-traffic"
    from chicken_traffic.cli import build_parser

    parsed = build_parser().parse_args(arguments[1:])  # the CLI takes the launch file's command as it is
    assert parsed.config == pod_yaml

    (driver,) = calls("Node")
    keywords = {keyword.arg: keyword.value for keyword in driver.keywords}
    assert (ast.literal_eval(keywords["package"]), ast.literal_eval(keywords["executable"])) == ("pod2_bringup", "Podcar_Steer_node.py")
    topics = default_config()["topics"]
    assert ast.literal_eval(keywords["remappings"]) == [(topics["cmd_vel"], topics["cmd_vel_out"])]
