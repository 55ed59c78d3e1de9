"""The standard ROS 2 message definitions, from ``rosbags`` plus the ``.msg`` files this package ships.

``rosbags`` carries the ROS 2 Humble definitions of std_msgs, geometry_msgs, nav_msgs and
visualization_msgs but not vision_msgs, people_msgs, the pod's yolov8_msgs or its pod2_msgs: those are
registered from ``msg/vision_msgs/*.msg``, ``msg/people_msgs/*.msg``, ``msg/yolov8_msgs/*.msg`` and ``msg/GameInfo.msg``. Recordings embed the full definitions
(``ros2msg`` schemas) so Foxglove and ``ros2 bag`` decode them without the packages installed.
"""

from __future__ import annotations

from functools import cache
from pathlib import Path
from typing import Any

MSG_DIR = Path(__file__).parent / "msg"

EXTRA_DEFINITIONS = {
    "pod2_msgs/msg/GameInfo": MSG_DIR / "GameInfo.msg",
    **{f"{package}/msg/{path.stem}": path for package in ("vision_msgs", "people_msgs", "yolov8_msgs") for path in sorted((MSG_DIR / package).glob("*.msg"))},
}
"""ROS 2 type name -> ``.msg`` file, for the types rosbags does not know."""


@cache
def typestore() -> Any:
    """A rosbags typestore of ROS 2 Humble with vision_msgs 4, people_msgs, the pod's yolov8_msgs and pod2_msgs/GameInfo registered."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    extra: dict[str, Any] = {}
    for name, path in EXTRA_DEFINITIONS.items():
        extra.update(get_types_from_msg(path.read_text(), name))
    store.register(extra)
    return store


@cache
def message_definition(ros_type: str) -> str:
    """The full ``ros2msg`` text of ``ros_type`` with every nested definition, as ``ros2 bag`` stores it."""
    text, _ = typestore().generate_msgdef(ros_type, ros_version=2)
    return text
