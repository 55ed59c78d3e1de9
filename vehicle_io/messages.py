"""ROS 2 messages as Cyclone DDS Python IDL structs, named as rmw_cyclonedds_cpp names them on the wire.

A ROS 2 message ``pkg/msg/Name`` travels as the DDS type ``pkg::msg::dds_::Name_`` in plain
little-endian CDR (XCDR1, encapsulation header ``00 01 00 00``); field order and types follow
the ``.msg`` definitions of ROS 2 Humble (identical on the wire in Jazzy and Kilted).
``vision_msgs`` is version 4 (Humble and later): ``Detection3D`` has ``results`` of
``ObjectHypothesisWithPose`` (a nested ``hypothesis`` plus ``pose``), ``bbox`` and a string
``id`` (the tracker's id); the older ``source_cloud``, ``is_tracking`` and ``tracking_id`` are gone.
``GameInfo`` is the pod's ``pod2_msgs/msg/GameInfo`` (``msg/GameInfo.msg`` beside this file);
``People`` is ``people_msgs/msg/People`` (wg-perception/people), tracked people with velocities.
``DiagnosticArray`` is ROS's standard ``diagnostic_msgs/msg/DiagnosticArray`` (``byte`` is IDL ``octet``).
``DetectionArray`` is the pod's ``yolov8_msgs/msg/DetectionArray`` (its fork of yolov8_ros, whose
``Detection`` adds ``velocity`` and ``trajectory`` to upstream's fields; ``msg/yolov8_msgs/``); its
``BoundingBox3D`` is :class:`YoloBoundingBox3D` here, beside vision_msgs' own. ``Odometry`` is nav_msgs'.
"""

# No `from __future__ import annotations`: cyclonedds resolves field types from live annotations.
from dataclasses import dataclass, field

from cyclonedds.idl import IdlStruct
from cyclonedds.idl import types as t


@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: t.int32 = 0
    nanosec: t.uint32 = 0


@dataclass
class Duration(IdlStruct, typename="builtin_interfaces::msg::dds_::Duration_"):
    sec: t.int32 = 0
    nanosec: t.uint32 = 0


@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class String(IdlStruct, typename="std_msgs::msg::dds_::String_"):
    data: str = ""


@dataclass
class ColorRGBA(IdlStruct, typename="std_msgs::msg::dds_::ColorRGBA_"):
    r: t.float32 = 0.0
    g: t.float32 = 0.0
    b: t.float32 = 0.0
    a: t.float32 = 0.0


@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: t.float64 = 0.0
    y: t.float64 = 0.0
    z: t.float64 = 0.0


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: t.float64 = 0.0
    y: t.float64 = 0.0
    z: t.float64 = 0.0


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: t.float64 = 0.0
    y: t.float64 = 0.0
    z: t.float64 = 0.0
    w: t.float64 = 1.0


@dataclass
class Pose(IdlStruct, typename="geometry_msgs::msg::dds_::Pose_"):
    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)


@dataclass
class PoseStamped(IdlStruct, typename="geometry_msgs::msg::dds_::PoseStamped_"):
    header: Header = field(default_factory=Header)
    pose: Pose = field(default_factory=Pose)


@dataclass
class PoseWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::PoseWithCovariance_"):
    pose: Pose = field(default_factory=Pose)
    covariance: t.array[t.float64, 36] = field(default_factory=lambda: [0.0] * 36)


@dataclass
class PoseWithCovarianceStamped(IdlStruct, typename="geometry_msgs::msg::dds_::PoseWithCovarianceStamped_"):
    header: Header = field(default_factory=Header)
    pose: PoseWithCovariance = field(default_factory=PoseWithCovariance)


@dataclass
class Twist(IdlStruct, typename="geometry_msgs::msg::dds_::Twist_"):
    linear: Vector3 = field(default_factory=Vector3)
    angular: Vector3 = field(default_factory=Vector3)


@dataclass
class Path(IdlStruct, typename="nav_msgs::msg::dds_::Path_"):
    header: Header = field(default_factory=Header)
    poses: t.sequence[PoseStamped] = field(default_factory=list)


@dataclass
class ObjectHypothesis(IdlStruct, typename="vision_msgs::msg::dds_::ObjectHypothesis_"):
    class_id: str = ""
    score: t.float64 = 0.0


@dataclass
class ObjectHypothesisWithPose(IdlStruct, typename="vision_msgs::msg::dds_::ObjectHypothesisWithPose_"):
    hypothesis: ObjectHypothesis = field(default_factory=ObjectHypothesis)
    pose: PoseWithCovariance = field(default_factory=PoseWithCovariance)


@dataclass
class BoundingBox3D(IdlStruct, typename="vision_msgs::msg::dds_::BoundingBox3D_"):
    center: Pose = field(default_factory=Pose)
    size: Vector3 = field(default_factory=Vector3)


@dataclass
class Detection3D(IdlStruct, typename="vision_msgs::msg::dds_::Detection3D_"):
    header: Header = field(default_factory=Header)
    results: t.sequence[ObjectHypothesisWithPose] = field(default_factory=list)
    bbox: BoundingBox3D = field(default_factory=BoundingBox3D)
    id: str = ""


@dataclass
class Detection3DArray(IdlStruct, typename="vision_msgs::msg::dds_::Detection3DArray_"):
    header: Header = field(default_factory=Header)
    detections: t.sequence[Detection3D] = field(default_factory=list)


@dataclass
class Point2D(IdlStruct, typename="yolov8_msgs::msg::dds_::Point2D_"):
    x: t.float64 = 0.0
    y: t.float64 = 0.0


@dataclass
class Vector2(IdlStruct, typename="yolov8_msgs::msg::dds_::Vector2_"):
    x: t.float64 = 0.0
    y: t.float64 = 0.0


@dataclass
class Pose2D(IdlStruct, typename="yolov8_msgs::msg::dds_::Pose2D_"):
    position: Point2D = field(default_factory=Point2D)
    theta: t.float64 = 0.0


@dataclass
class BoundingBox2D(IdlStruct, typename="yolov8_msgs::msg::dds_::BoundingBox2D_"):
    center: Pose2D = field(default_factory=Pose2D)
    size: Vector2 = field(default_factory=Vector2)


@dataclass
class YoloBoundingBox3D(IdlStruct, typename="yolov8_msgs::msg::dds_::BoundingBox3D_"):
    center: Pose = field(default_factory=Pose)
    size: Vector3 = field(default_factory=Vector3)
    frame_id: str = ""


@dataclass
class Mask(IdlStruct, typename="yolov8_msgs::msg::dds_::Mask_"):
    height: t.int32 = 0
    width: t.int32 = 0
    data: t.sequence[Point2D] = field(default_factory=list)


@dataclass
class KeyPoint2D(IdlStruct, typename="yolov8_msgs::msg::dds_::KeyPoint2D_"):
    id: t.int32 = 0
    point: Point2D = field(default_factory=Point2D)
    score: t.float64 = 0.0


@dataclass
class KeyPoint2DArray(IdlStruct, typename="yolov8_msgs::msg::dds_::KeyPoint2DArray_"):
    data: t.sequence[KeyPoint2D] = field(default_factory=list)


@dataclass
class KeyPoint3D(IdlStruct, typename="yolov8_msgs::msg::dds_::KeyPoint3D_"):
    id: t.int32 = 0
    point: Point = field(default_factory=Point)
    score: t.float64 = 0.0


@dataclass
class KeyPoint3DArray(IdlStruct, typename="yolov8_msgs::msg::dds_::KeyPoint3DArray_"):
    data: t.sequence[KeyPoint3D] = field(default_factory=list)
    frame_id: str = ""


@dataclass
class Detection(IdlStruct, typename="yolov8_msgs::msg::dds_::Detection_"):
    """One yolov8 detection; ``id`` is the tracker's id, ``bbox3d.center.position`` the position (in ``bbox3d.frame_id``)."""

    class_id: t.int32 = 0
    class_name: str = ""
    score: t.float64 = 0.0
    id: str = ""
    bbox: BoundingBox2D = field(default_factory=BoundingBox2D)
    bbox3d: YoloBoundingBox3D = field(default_factory=YoloBoundingBox3D)
    velocity: Twist = field(default_factory=Twist)
    trajectory: Pose = field(default_factory=Pose)
    mask: Mask = field(default_factory=Mask)
    keypoints: KeyPoint2DArray = field(default_factory=KeyPoint2DArray)
    keypoints3d: KeyPoint3DArray = field(default_factory=KeyPoint3DArray)


@dataclass
class DetectionArray(IdlStruct, typename="yolov8_msgs::msg::dds_::DetectionArray_"):
    header: Header = field(default_factory=Header)
    detections: t.sequence[Detection] = field(default_factory=list)


@dataclass
class TwistWithCovariance(IdlStruct, typename="geometry_msgs::msg::dds_::TwistWithCovariance_"):
    twist: Twist = field(default_factory=Twist)
    covariance: t.array[t.float64, 36] = field(default_factory=lambda: [0.0] * 36)


@dataclass
class Odometry(IdlStruct, typename="nav_msgs::msg::dds_::Odometry_"):
    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    pose: PoseWithCovariance = field(default_factory=PoseWithCovariance)
    twist: TwistWithCovariance = field(default_factory=TwistWithCovariance)


@dataclass
class Person(IdlStruct, typename="people_msgs::msg::dds_::Person_"):
    name: str = ""
    position: Point = field(default_factory=Point)
    velocity: Point = field(default_factory=Point)
    reliability: t.float64 = 0.0
    tagnames: t.sequence[str] = field(default_factory=list)
    tags: t.sequence[str] = field(default_factory=list)


@dataclass
class People(IdlStruct, typename="people_msgs::msg::dds_::People_"):
    header: Header = field(default_factory=Header)
    people: t.sequence[Person] = field(default_factory=list)


@dataclass
class CompressedImage(IdlStruct, typename="sensor_msgs::msg::dds_::CompressedImage_"):
    header: Header = field(default_factory=Header)
    format: str = ""
    data: t.sequence[t.uint8] = field(default_factory=list)


@dataclass
class UVCoordinate(IdlStruct, typename="visualization_msgs::msg::dds_::UVCoordinate_"):
    u: t.float32 = 0.0
    v: t.float32 = 0.0


@dataclass
class MeshFile(IdlStruct, typename="visualization_msgs::msg::dds_::MeshFile_"):
    filename: str = ""
    data: t.sequence[t.uint8] = field(default_factory=list)


@dataclass
class Marker(IdlStruct, typename="visualization_msgs::msg::dds_::Marker_"):
    header: Header = field(default_factory=Header)
    ns: str = ""
    id: t.int32 = 0
    type: t.int32 = 0
    action: t.int32 = 0
    pose: Pose = field(default_factory=Pose)
    scale: Vector3 = field(default_factory=Vector3)
    color: ColorRGBA = field(default_factory=ColorRGBA)
    lifetime: Duration = field(default_factory=Duration)
    frame_locked: bool = False
    points: t.sequence[Point] = field(default_factory=list)
    colors: t.sequence[ColorRGBA] = field(default_factory=list)
    texture_resource: str = ""
    texture: CompressedImage = field(default_factory=CompressedImage)
    uv_coordinates: t.sequence[UVCoordinate] = field(default_factory=list)
    text: str = ""
    mesh_resource: str = ""
    mesh_file: MeshFile = field(default_factory=MeshFile)
    mesh_use_embedded_materials: bool = False

    SPHERE = 2
    ADD = 0
    DELETE = 2


@dataclass
class GameInfo(IdlStruct, typename="pod2_msgs::msg::dds_::GameInfo_"):
    """One decision; player 1 is the vehicle, player 2 the pedestrian (the pod's convention)."""

    header: Header = field(default_factory=Header)
    game_played: bool = False
    yielding: bool = False
    player1discrete: t.int32 = 0
    player2discrete: t.int32 = 0
    player1yieldprob: t.float64 = 0.0
    player2yieldprob: t.float64 = 0.0
    player1_pose: Pose = field(default_factory=Pose)
    player2_pose: Pose = field(default_factory=Pose)


@dataclass
class KeyValue(IdlStruct, typename="diagnostic_msgs::msg::dds_::KeyValue_"):
    key: str = ""
    value: str = ""


@dataclass
class DiagnosticStatus(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticStatus_"):
    level: t.byte = 0
    name: str = ""
    message: str = ""
    hardware_id: str = ""
    values: t.sequence[KeyValue] = field(default_factory=list)

    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3


@dataclass
class DiagnosticArray(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticArray_"):
    header: Header = field(default_factory=Header)
    status: t.sequence[DiagnosticStatus] = field(default_factory=list)


def ros_type_name(message_type: type[IdlStruct]) -> str:
    """The ROS 2 name ``pkg/msg/Name`` of a message class, from its DDS type name."""
    return ros_name_of_dds_type(message_type.__idl_typename__)


def ros_name_of_dds_type(dds_type: str) -> str:
    """``pkg/msg/Name`` of a DDS type name as rmw_cyclonedds_cpp spells it (``pkg::msg::dds_::Name_``); another
    name (not a ROS 2 message) is returned as it is."""
    package, _, name = dds_type.replace("::", "/").rpartition("/")
    if not package.endswith("/dds_") or not name.endswith("_"):
        return dds_type
    return f"{package.removesuffix('/dds_')}/{name.removesuffix('_')}"


ROS_TYPES: dict[str, type[IdlStruct]] = {
    ros_type_name(cls): cls
    for cls in (Time, Duration, Header, String, ColorRGBA, Point, Vector3, Quaternion, Pose, PoseStamped,
                PoseWithCovariance, PoseWithCovarianceStamped, Twist, Path, ObjectHypothesis,
                ObjectHypothesisWithPose, BoundingBox3D, Detection3D, Detection3DArray, Person, People, CompressedImage,
                UVCoordinate, MeshFile, Marker, GameInfo, KeyValue, DiagnosticStatus, DiagnosticArray, Point2D, Vector2, Pose2D,
                BoundingBox2D, YoloBoundingBox3D, Mask, KeyPoint2D, KeyPoint2DArray, KeyPoint3D, KeyPoint3DArray, Detection,
                DetectionArray, TwistWithCovariance, Odometry)
}
"""Every message class by its ROS 2 name, e.g. ``"geometry_msgs/msg/Twist"``."""


def stamp(time_ns: int) -> Time:
    """A ROS time from integer nanoseconds since the epoch."""
    return Time(sec=time_ns // 1_000_000_000, nanosec=time_ns % 1_000_000_000)


def stamp_ns(time: Time) -> int:
    """Integer nanoseconds of a ROS time."""
    return time.sec * 1_000_000_000 + time.nanosec
