"""ROS 2 message types for Eclipse Cyclone DDS, written here from the ROS 2 `.msg` files
(std_msgs, builtin_interfaces, geometry_msgs, nav_msgs, sensor_msgs, vision_msgs) and named as
ROS 2's DDS middlewares name them (`sensor_msgs::msg::dds_::Image_`), so that a Cyclone
participant is a ROS 2 node written by someone else: nothing here comes from fruitcount."""

import os
import textwrap
from dataclasses import dataclass, field

from cyclonedds.idl import IdlStruct, types


def _t(name):
    package, _, short = name.partition("/msg/")
    return f"{package}::msg::dds_::{short}_"


# builtin_interfaces/msg/Time: int32 sec, uint32 nanosec
@dataclass
class Time(IdlStruct, typename=_t("builtin_interfaces/msg/Time")):
    sec: types.int32 = 0
    nanosec: types.uint32 = 0


# std_msgs/msg/Header: builtin_interfaces/Time stamp, string frame_id
@dataclass
class Header(IdlStruct, typename=_t("std_msgs/msg/Header")):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@dataclass
class String(IdlStruct, typename=_t("std_msgs/msg/String")):
    data: str = ""


@dataclass
class Int32(IdlStruct, typename=_t("std_msgs/msg/Int32")):
    data: types.int32 = 0


# std_msgs/msg/Empty has no fields; its IDL carries one placeholder byte.
@dataclass
class Empty(IdlStruct, typename=_t("std_msgs/msg/Empty")):
    structure_needs_at_least_one_member: types.uint8 = 0


@dataclass
class Point(IdlStruct, typename=_t("geometry_msgs/msg/Point")):
    x: types.float64 = 0.0
    y: types.float64 = 0.0
    z: types.float64 = 0.0


@dataclass
class Vector3(IdlStruct, typename=_t("geometry_msgs/msg/Vector3")):
    x: types.float64 = 0.0
    y: types.float64 = 0.0
    z: types.float64 = 0.0


@dataclass
class Quaternion(IdlStruct, typename=_t("geometry_msgs/msg/Quaternion")):
    x: types.float64 = 0.0
    y: types.float64 = 0.0
    z: types.float64 = 0.0
    w: types.float64 = 1.0


@dataclass
class Pose(IdlStruct, typename=_t("geometry_msgs/msg/Pose")):
    position: Point = field(default_factory=Point)
    orientation: Quaternion = field(default_factory=Quaternion)


@dataclass
class PoseWithCovariance(IdlStruct, typename=_t("geometry_msgs/msg/PoseWithCovariance")):
    pose: Pose = field(default_factory=Pose)
    covariance: types.array[types.float64, 36] = field(default_factory=lambda: [0.0] * 36)


@dataclass
class Twist(IdlStruct, typename=_t("geometry_msgs/msg/Twist")):
    linear: Vector3 = field(default_factory=Vector3)
    angular: Vector3 = field(default_factory=Vector3)


@dataclass
class TwistWithCovariance(IdlStruct, typename=_t("geometry_msgs/msg/TwistWithCovariance")):
    twist: Twist = field(default_factory=Twist)
    covariance: types.array[types.float64, 36] = field(default_factory=lambda: [0.0] * 36)


# nav_msgs/msg/Odometry: Header header, string child_frame_id, PoseWithCovariance pose,
# TwistWithCovariance twist
@dataclass
class Odometry(IdlStruct, typename=_t("nav_msgs/msg/Odometry")):
    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    pose: PoseWithCovariance = field(default_factory=PoseWithCovariance)
    twist: TwistWithCovariance = field(default_factory=TwistWithCovariance)


# sensor_msgs/msg/Image
@dataclass
class Image(IdlStruct, typename=_t("sensor_msgs/msg/Image")):
    header: Header = field(default_factory=Header)
    height: types.uint32 = 0
    width: types.uint32 = 0
    encoding: str = ""
    is_bigendian: types.uint8 = 0
    step: types.uint32 = 0
    data: types.sequence[types.uint8] = b""


@dataclass
class RegionOfInterest(IdlStruct, typename=_t("sensor_msgs/msg/RegionOfInterest")):
    x_offset: types.uint32 = 0
    y_offset: types.uint32 = 0
    height: types.uint32 = 0
    width: types.uint32 = 0
    do_rectify: bool = False


# sensor_msgs/msg/CameraInfo
@dataclass
class CameraInfo(IdlStruct, typename=_t("sensor_msgs/msg/CameraInfo")):
    header: Header = field(default_factory=Header)
    height: types.uint32 = 0
    width: types.uint32 = 0
    distortion_model: str = ""
    d: types.sequence[types.float64] = field(default_factory=list)
    k: types.array[types.float64, 9] = field(default_factory=lambda: [0.0] * 9)
    r: types.array[types.float64, 9] = field(default_factory=lambda: [0.0] * 9)
    p: types.array[types.float64, 12] = field(default_factory=lambda: [0.0] * 12)
    binning_x: types.uint32 = 0
    binning_y: types.uint32 = 0
    roi: RegionOfInterest = field(default_factory=RegionOfInterest)


# vision_msgs (Humble/Jazzy): Point2D, Pose2D, BoundingBox2D, ObjectHypothesis,
# ObjectHypothesisWithPose, Detection2D, Detection2DArray
@dataclass
class Point2D(IdlStruct, typename=_t("vision_msgs/msg/Point2D")):
    x: types.float64 = 0.0
    y: types.float64 = 0.0


@dataclass
class Pose2D(IdlStruct, typename=_t("vision_msgs/msg/Pose2D")):
    position: Point2D = field(default_factory=Point2D)
    theta: types.float64 = 0.0


@dataclass
class BoundingBox2D(IdlStruct, typename=_t("vision_msgs/msg/BoundingBox2D")):
    center: Pose2D = field(default_factory=Pose2D)
    size_x: types.float64 = 0.0
    size_y: types.float64 = 0.0


@dataclass
class ObjectHypothesis(IdlStruct, typename=_t("vision_msgs/msg/ObjectHypothesis")):
    class_id: str = ""
    score: types.float64 = 0.0


@dataclass
class ObjectHypothesisWithPose(IdlStruct, typename=_t("vision_msgs/msg/ObjectHypothesisWithPose")):
    hypothesis: ObjectHypothesis = field(default_factory=ObjectHypothesis)
    pose: PoseWithCovariance = field(default_factory=PoseWithCovariance)


@dataclass
class Detection2D(IdlStruct, typename=_t("vision_msgs/msg/Detection2D")):
    header: Header = field(default_factory=Header)
    results: types.sequence[ObjectHypothesisWithPose] = field(default_factory=list)
    bbox: BoundingBox2D = field(default_factory=BoundingBox2D)
    id: str = ""


@dataclass
class Detection2DArray(IdlStruct, typename=_t("vision_msgs/msg/Detection2DArray")):
    header: Header = field(default_factory=Header)
    detections: types.sequence[Detection2D] = field(default_factory=list)


# std_msgs/msg/Bool: bool data
@dataclass
class Bool(IdlStruct, typename=_t("std_msgs/msg/Bool")):
    data: bool = False


# builtin_interfaces/msg/Duration: int32 sec, uint32 nanosec
@dataclass
class Duration(IdlStruct, typename=_t("builtin_interfaces/msg/Duration")):
    sec: types.int32 = 0
    nanosec: types.uint32 = 0


# rosgraph_msgs/msg/Clock: builtin_interfaces/Time clock
@dataclass
class Clock(IdlStruct, typename=_t("rosgraph_msgs/msg/Clock")):
    clock: Time = field(default_factory=Time)


# geometry_msgs/msg/PoseStamped: std_msgs/Header header, Pose pose
@dataclass
class PoseStamped(IdlStruct, typename=_t("geometry_msgs/msg/PoseStamped")):
    header: Header = field(default_factory=Header)
    pose: Pose = field(default_factory=Pose)


# geometry_msgs/msg/Transform: Vector3 translation, Quaternion rotation
@dataclass
class Transform(IdlStruct, typename=_t("geometry_msgs/msg/Transform")):
    translation: Vector3 = field(default_factory=Vector3)
    rotation: Quaternion = field(default_factory=Quaternion)


# geometry_msgs/msg/TransformStamped: std_msgs/Header header, string child_frame_id,
# Transform transform
@dataclass
class TransformStamped(IdlStruct, typename=_t("geometry_msgs/msg/TransformStamped")):
    header: Header = field(default_factory=Header)
    child_frame_id: str = ""
    transform: Transform = field(default_factory=Transform)


# tf2_msgs/msg/TFMessage: geometry_msgs/TransformStamped[] transforms
@dataclass
class TFMessage(IdlStruct, typename=_t("tf2_msgs/msg/TFMessage")):
    transforms: types.sequence[TransformStamped] = field(default_factory=list)


# trajectory_msgs/msg/MultiDOFJointTrajectoryPoint: geometry_msgs/Transform[] transforms,
# geometry_msgs/Twist[] velocities, geometry_msgs/Twist[] accelerations,
# builtin_interfaces/Duration time_from_start
@dataclass
class MultiDOFJointTrajectoryPoint(
    IdlStruct, typename=_t("trajectory_msgs/msg/MultiDOFJointTrajectoryPoint")
):
    transforms: types.sequence[Transform] = field(default_factory=list)
    velocities: types.sequence[Twist] = field(default_factory=list)
    accelerations: types.sequence[Twist] = field(default_factory=list)
    time_from_start: Duration = field(default_factory=Duration)


# trajectory_msgs/msg/MultiDOFJointTrajectory: std_msgs/Header header, string[] joint_names,
# MultiDOFJointTrajectoryPoint[] points
@dataclass
class MultiDOFJointTrajectory(IdlStruct, typename=_t("trajectory_msgs/msg/MultiDOFJointTrajectory")):
    header: Header = field(default_factory=Header)
    joint_names: types.sequence[str] = field(default_factory=list)
    points: types.sequence[MultiDOFJointTrajectoryPoint] = field(default_factory=list)


LOOPBACK_CONFIG = textwrap.dedent(
    """\
    <CycloneDDS><Domain id="any">
      <General><Interfaces><NetworkInterface name="lo"/></Interfaces>
        <AllowMulticast>false</AllowMulticast></General>
      <Discovery><ParticipantIndex>auto</ParticipantIndex>
        <MaxAutoParticipantIndex>30</MaxAutoParticipantIndex>
        <Peers><Peer address="127.0.0.1"/></Peers></Discovery>
    </Domain></CycloneDDS>
    """
)


def loopback_env(domain_id):
    """The environment of a ROS 2 system kept to this machine: ROS 2's own switches (Jazzy's
    and Humble's) for fruitcount, and a Cyclone configuration on `lo` for the Cyclone side."""
    env = dict(os.environ)
    env.update(
        ROS_DOMAIN_ID=str(domain_id),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
        ROS_LOCALHOST_ONLY="1",
        CYCLONEDDS_URI=LOOPBACK_CONFIG.replace("\n", ""),
    )
    return env
