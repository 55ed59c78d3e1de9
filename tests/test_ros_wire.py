"""Wire-level check: the CDR our Cyclone IDL types produce equals what rosbags serializes from the .msg definitions."""

from __future__ import annotations

import math
from dataclasses import fields

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

pytest.importorskip("cyclonedds")
pytest.importorskip("rosbags")

from rosbags.typesys.store import Nodetype  # noqa: E402

from vehicle_io import messages as m  # noqa: E402
from vehicle_io.schemas import typestore  # noqa: E402

NUMPY_TYPES = {"bool": np.bool_, "int8": np.int8, "uint8": np.uint8, "int16": np.int16, "uint16": np.uint16, "int32": np.int32,
               "uint32": np.uint32, "int64": np.int64, "uint64": np.uint64, "float32": np.float32, "float64": np.float64}


def to_rosbags(message, ros_type: str):
    """An independent rosbags message object with the values of our ``message``, built from rosbags' field definitions."""
    store = typestore()
    values = {}
    for name, (kind, detail) in store.fielddefs[ros_type][1]:
        value = getattr(message, name)
        if kind == Nodetype.NAME:
            values[name] = to_rosbags(value, detail)
        elif kind == Nodetype.BASE and detail[0] == "byte":  # rosbags packs ROS's byte (an octet) as int8: the same bits
            values[name] = value - 256 if value > 127 else value
        elif kind == Nodetype.BASE:
            values[name] = value
        else:  # ARRAY or SEQUENCE
            (item_kind, item), _ = detail
            if item_kind == Nodetype.NAME:
                values[name] = [to_rosbags(v, item) for v in value]
            elif item[0] == "string":
                values[name] = list(value)
            else:
                values[name] = np.array(value, dtype=NUMPY_TYPES[item[0]])
    return store.types[ros_type](**values)


def assert_same_wire(message) -> None:
    ros_type = m.ros_type_name(type(message))
    ours = message.serialize()
    theirs = bytes(typestore().serialize_cdr(to_rosbags(message, ros_type), ros_type))
    assert ours[:4] == b"\x00\x01\x00\x00", "little-endian plain CDR encapsulation, as ROS 2 sends"
    assert ours == theirs
    assert type(message).deserialize(theirs) == message


# Values that survive float32 (ColorRGBA, UVCoordinate) unchanged, so the round trip compares equal.
floats = st.floats(allow_nan=False, width=32)
doubles = st.floats(allow_nan=False)
texts = st.text(alphabet=st.characters(codec="utf-8", exclude_characters="\x00"), max_size=12)
int32s = st.integers(-(2**31), 2**31 - 1)
times = st.builds(m.Time, sec=int32s, nanosec=st.integers(0, 999_999_999))
headers = st.builds(m.Header, stamp=times, frame_id=texts)
points = st.builds(m.Point, x=doubles, y=doubles, z=doubles)
vectors = st.builds(m.Vector3, x=doubles, y=doubles, z=doubles)
quaternions = st.builds(m.Quaternion, x=doubles, y=doubles, z=doubles, w=doubles)
poses = st.builds(m.Pose, position=points, orientation=quaternions)
covariances = st.builds(m.PoseWithCovariance, pose=poses, covariance=st.lists(doubles, min_size=36, max_size=36))
colors = st.builds(m.ColorRGBA, r=floats, g=floats, b=floats, a=floats)
byte_lists = st.lists(st.integers(0, 255), max_size=9)

twists = st.builds(m.Twist, linear=vectors, angular=vectors)
paths = st.builds(m.Path, header=headers, poses=st.lists(st.builds(m.PoseStamped, header=headers, pose=poses), max_size=5))
pose_stamped = st.builds(m.PoseWithCovarianceStamped, header=headers, pose=covariances)
detections = st.builds(
    m.Detection3DArray,
    header=headers,
    detections=st.lists(st.builds(
        m.Detection3D,
        header=headers,
        results=st.lists(st.builds(m.ObjectHypothesisWithPose, hypothesis=st.builds(m.ObjectHypothesis, class_id=texts, score=doubles), pose=covariances), max_size=3),
        bbox=st.builds(m.BoundingBox3D, center=poses, size=vectors),
        id=texts,
    ), max_size=4),
)
people = st.builds(m.People, header=headers, people=st.lists(st.builds(
    m.Person, name=texts, position=points, velocity=points, reliability=doubles,
    tagnames=st.lists(texts, max_size=3), tags=st.lists(texts, max_size=3)), max_size=3))
markers = st.builds(
    m.Marker,
    header=headers, ns=texts, id=int32s, type=st.integers(0, 11), action=st.integers(0, 3), pose=poses, scale=vectors,
    color=colors, lifetime=st.builds(m.Duration, sec=int32s, nanosec=st.integers(0, 999_999_999)), frame_locked=st.booleans(),
    points=st.lists(points, max_size=4), colors=st.lists(colors, max_size=4), texture_resource=texts,
    texture=st.builds(m.CompressedImage, header=headers, format=texts, data=byte_lists),
    uv_coordinates=st.lists(st.builds(m.UVCoordinate, u=floats, v=floats), max_size=3), text=texts, mesh_resource=texts,
    mesh_file=st.builds(m.MeshFile, filename=texts, data=byte_lists), mesh_use_embedded_materials=st.booleans(),
)
game_infos = st.builds(
    m.GameInfo, header=headers, game_played=st.booleans(), yielding=st.booleans(), player1discrete=int32s,
    player2discrete=int32s, player1yieldprob=doubles, player2yieldprob=doubles, player1_pose=poses, player2_pose=poses,
)

point2ds = st.builds(m.Point2D, x=doubles, y=doubles)
yolo_detections = st.builds(
    m.DetectionArray,
    header=headers,
    detections=st.lists(st.builds(
        m.Detection,
        class_id=int32s, class_name=texts, score=doubles, id=texts,
        bbox=st.builds(m.BoundingBox2D, center=st.builds(m.Pose2D, position=point2ds, theta=doubles), size=st.builds(m.Vector2, x=doubles, y=doubles)),
        bbox3d=st.builds(m.YoloBoundingBox3D, center=poses, size=vectors, frame_id=texts),
        velocity=twists, trajectory=poses,
        mask=st.builds(m.Mask, height=int32s, width=int32s, data=st.lists(point2ds, max_size=3)),
        keypoints=st.builds(m.KeyPoint2DArray, data=st.lists(st.builds(m.KeyPoint2D, id=int32s, point=point2ds, score=doubles), max_size=3)),
        keypoints3d=st.builds(m.KeyPoint3DArray, data=st.lists(st.builds(m.KeyPoint3D, id=int32s, point=points, score=doubles), max_size=3),
                              frame_id=texts),
    ), max_size=3),
)
odometries = st.builds(m.Odometry, header=headers, child_frame_id=texts, pose=covariances,
                       twist=st.builds(m.TwistWithCovariance, twist=twists, covariance=st.lists(doubles, min_size=36, max_size=36)))

diagnostic_arrays = st.builds(m.DiagnosticArray, header=headers, status=st.lists(st.builds(
    m.DiagnosticStatus, level=st.integers(0, 255), name=texts, message=texts, hardware_id=texts,
    values=st.lists(st.builds(m.KeyValue, key=texts, value=texts), max_size=4)), max_size=3))


@pytest.mark.parametrize("strategy", [twists, paths, pose_stamped, detections, markers, game_infos, people, diagnostic_arrays,
                                      yolo_detections, odometries],
                         ids=["Twist", "Path", "PoseWithCovarianceStamped", "Detection3DArray", "Marker", "GameInfo", "People",
                              "DiagnosticArray", "yolov8 DetectionArray", "Odometry"])
@given(data=st.data())
def test_cdr_bytes_equal_rosbags(strategy, data):
    assert_same_wire(data.draw(strategy))


def test_typical_messages_equal_rosbags():
    """The messages the node really sends and takes, NaN probabilities of a no-game GameInfo included."""
    header = m.Header(m.stamp(1_700_000_000_123_456_789), "map")
    assert_same_wire(m.Twist(m.Vector3(0.2, 0.0, 0.0), m.Vector3(0.0, 0.0, -0.3)))
    assert_same_wire(m.Path(header, [m.PoseStamped(header, m.Pose(m.Point(x, 0.5 * x, 0.0))) for x in range(7)]))
    assert_same_wire(m.Detection3DArray(header, [m.Detection3D(header, [m.ObjectHypothesisWithPose(m.ObjectHypothesis("person", 0.9))], m.BoundingBox3D(m.Pose(m.Point(1.0, -3.0, 0.9)), m.Vector3(0.5, 0.5, 1.8)), "17")]))
    assert_same_wire(m.String('{"reason": "no-pedestrian"}'))
    no_game = m.GameInfo(header, False, False, -1, -1, math.nan, math.nan)
    ours = no_game.serialize()
    store = typestore()
    assert ours == bytes(store.serialize_cdr(to_rosbags(no_game, "pod2_msgs/msg/GameInfo"), "pod2_msgs/msg/GameInfo"))


def test_diagnostics_bytes_by_hand():
    """One DiagnosticArray laid out by hand from the CDR rules (strings: a 4-aligned uint32 length counting the NUL;
    ``byte`` is one octet), independently of both serializers; rosbags agrees."""
    message = m.DiagnosticArray(m.Header(m.Time(7, 9), ""), [m.DiagnosticStatus(2, "e", "", "h", [m.KeyValue("k", "v")])])
    expected = bytes.fromhex(
        "00010000"  # encapsulation: plain CDR, little endian
        "07000000 09000000"  # header.stamp: sec, nanosec
        "01000000 00 000000"  # header.frame_id "" (length 1: the NUL), 3 bytes of padding
        "01000000"  # status: one element
        "02 000000"  # level ERROR (one octet), padding to the next length
        "02000000 6500 0000"  # name "e", padding
        "01000000 00 000000"  # message "", padding
        "02000000 6800 0000"  # hardware_id "h", padding
        "01000000"  # values: one KeyValue
        "02000000 6b00 0000"  # key "k", padding
        "02000000 7600"  # value "v"
    )
    assert message.serialize() == expected
    assert_same_wire(message)


def test_type_names_are_ros2_dds_names():
    assert m.Twist.__idl_typename__ == "geometry_msgs::msg::dds_::Twist_"
    assert m.Header.__idl_typename__ == "std_msgs::msg::dds_::Header_"
    assert m.Time.__idl_typename__ == "builtin_interfaces::msg::dds_::Time_"
    assert m.Detection3DArray.__idl_typename__ == "vision_msgs::msg::dds_::Detection3DArray_"
    assert m.Marker.__idl_typename__ == "visualization_msgs::msg::dds_::Marker_"
    assert m.GameInfo.__idl_typename__ == "pod2_msgs::msg::dds_::GameInfo_"
    assert m.DiagnosticArray.__idl_typename__ == "diagnostic_msgs::msg::dds_::DiagnosticArray_"
    assert m.DiagnosticStatus.__idl_typename__ == "diagnostic_msgs::msg::dds_::DiagnosticStatus_"
    assert m.KeyValue.__idl_typename__ == "diagnostic_msgs::msg::dds_::KeyValue_"


@pytest.mark.parametrize("ros_type", sorted(m.ROS_TYPES))
def test_field_names_and_order_match_the_definitions(ros_type):
    """Every class has exactly the fields of the standard definition, in order (field order is the wire order)."""
    ours = [f.name for f in fields(m.ROS_TYPES[ros_type])]
    assert ours == [name for name, _ in typestore().fielddefs[ros_type][1]]


def test_game_info_is_the_pods_definition():
    """GameInfo carries exactly the pod's fields (docs/model.md), from the shipped .msg file."""
    assert [f.name for f in fields(m.GameInfo)] == [
        "header", "game_played", "yielding", "player1discrete", "player2discrete",
        "player1yieldprob", "player2yieldprob", "player1_pose", "player2_pose",
    ]


def test_yolov8_types_are_the_pods_fork():
    """The pod's yolov8_msgs, field for field in wire order as its fork defines them (velocity and trajectory added to
    upstream's Detection), written out here independently of the .msg files and the classes; DDS names as rmw's."""
    store = typestore()
    expected = {
        "DetectionArray": ["header", "detections"],
        "Detection": ["class_id", "class_name", "score", "id", "bbox", "bbox3d", "velocity", "trajectory", "mask", "keypoints", "keypoints3d"],
        "BoundingBox2D": ["center", "size"], "Pose2D": ["position", "theta"], "Point2D": ["x", "y"], "Vector2": ["x", "y"],
        "BoundingBox3D": ["center", "size", "frame_id"], "Mask": ["height", "width", "data"], "KeyPoint2DArray": ["data"],
        "KeyPoint2D": ["id", "point", "score"], "KeyPoint3DArray": ["data", "frame_id"], "KeyPoint3D": ["id", "point", "score"],
    }
    for name, names in expected.items():
        assert [field for field, _ in store.fielddefs[f"yolov8_msgs/msg/{name}"][1]] == names, name
    kinds = dict(store.fielddefs["yolov8_msgs/msg/Detection"][1])
    assert kinds["velocity"][1] == "geometry_msgs/msg/Twist" and kinds["trajectory"][1] == "geometry_msgs/msg/Pose"
    assert kinds["bbox3d"][1] == "yolov8_msgs/msg/BoundingBox3D" and kinds["class_id"][1][0] == "int32"
    assert m.DetectionArray.__idl_typename__ == "yolov8_msgs::msg::dds_::DetectionArray_"
    assert m.YoloBoundingBox3D.__idl_typename__ == "yolov8_msgs::msg::dds_::BoundingBox3D_"
    assert m.Odometry.__idl_typename__ == "nav_msgs::msg::dds_::Odometry_"


def test_a_yolov8_detection_by_hand():
    """One Detection's first bytes laid out by hand from the CDR rules, independently of both serializers."""
    detection = m.Detection(class_id=0, class_name="person", score=0.5, id="7")
    data = m.DetectionArray(m.Header(m.Time(1, 2), "map"), [detection]).serialize()
    expected_start = bytes.fromhex(
        "00010000"  # encapsulation
        "01000000 02000000"  # stamp
        "04000000 6d617000"  # frame_id "map"
        "01000000"  # one detection
        "00000000"  # class_id 0
        "07000000 706572736f6e00 0000000000"  # class_name "person" ends at payload byte 35: 5 bytes pad the double to 40
        "000000000000e03f"  # score 0.5
        "02000000 3700"  # id "7"
    )
    assert data.startswith(expected_start)
    assert_same_wire(m.DetectionArray(m.Header(m.Time(1, 2), "map"), [detection]))


@pytest.mark.parametrize(("dds", "ros"), [("yolov8_msgs::msg::dds_::DetectionArray_", "yolov8_msgs/msg/DetectionArray"),
                                          ("vision_msgs::msg::dds_::Detection3DArray_", "vision_msgs/msg/Detection3DArray"),
                                          ("SomeVendorType", "SomeVendorType")])
def test_dds_type_names_read_as_ros_names(dds, ros):
    assert m.ros_name_of_dds_type(dds) == ros
