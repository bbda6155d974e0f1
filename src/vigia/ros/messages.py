"""ROS 2 messages to and from vigia's values, with the ``rosbags`` type store (no ROS needed).

Times are seconds as floats in vigia and ``builtin_interfaces/msg/Time`` (or integer nanoseconds
for bag timestamps) in ROS; poses are planar: ``theta`` is the yaw of the quaternion.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from vigia.core.telemetry import Telemetry
from vigia.extras import require

_typesys = require("ros", "rosbags.typesys")
Stores, get_typestore = _typesys.Stores, _typesys.get_typestore

#: The type store vigia reads and writes with: ROS 2 Humble's standard messages.
TYPESTORE = get_typestore(Stores.ROS2_HUMBLE)
T = TYPESTORE.types

ODOMETRY = "nav_msgs/msg/Odometry"
TWIST = "geometry_msgs/msg/Twist"
TWIST_STAMPED = "geometry_msgs/msg/TwistStamped"
PATH = "nav_msgs/msg/Path"
POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
POSE_COVARIANCE_STAMPED = "geometry_msgs/msg/PoseWithCovarianceStamped"
DIAGNOSTIC_ARRAY = "diagnostic_msgs/msg/DiagnosticArray"
STRING = "std_msgs/msg/String"
FLOAT64 = "std_msgs/msg/Float64"


def nanoseconds(t: float) -> int:
    return round(t * 1e9)


def stamp(t: float) -> Any:
    ns = nanoseconds(t)
    return T["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def seconds(time_msg: Any) -> float:
    return time_msg.sec + time_msg.nanosec * 1e-9


def header(t: float, frame: str) -> Any:
    return T["std_msgs/msg/Header"](stamp=stamp(t), frame_id=frame)


def yaw(q: Any) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def _pose(x: float, y: float, theta: float) -> Any:
    return T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
        orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(theta / 2),
                                                      w=math.cos(theta / 2)))


def _twist(v: float, w: float) -> Any:
    vec = T["geometry_msgs/msg/Vector3"]
    return T["geometry_msgs/msg/Twist"](linear=vec(x=v, y=0.0, z=0.0),
                                        angular=vec(x=0.0, y=0.0, z=w))


def odometry(s: Telemetry, frame: str = "map") -> Any:
    """The sample's pose estimate and measured speeds as ``nav_msgs/msg/Odometry``."""
    cov = np.zeros(36)
    return T[ODOMETRY](
        header=header(s.t, frame), child_frame_id="base_link",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=_pose(s.x, s.y, s.theta),
                                                       covariance=cov),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=_twist(s.v, s.w),
                                                         covariance=cov.copy()))


def command(s: Telemetry) -> Any:
    """The sample's commanded speeds as ``geometry_msgs/msg/Twist``."""
    return _twist(s.v_cmd, s.w_cmd)


def plan(t: float, path: np.ndarray, frame: str = "map") -> Any:
    """A plan ``(N, 2)`` as ``nav_msgs/msg/Path``."""
    return T[PATH](header=header(t, frame), poses=[
        T[POSE_STAMPED](header=header(t, frame), pose=_pose(float(x), float(y), 0.0))
        for x, y in path])


def goal(t: float, xy: tuple[float, float], frame: str = "map") -> Any:
    """A goal as ``geometry_msgs/msg/PoseStamped``."""
    return T[POSE_STAMPED](header=header(t, frame), pose=_pose(xy[0], xy[1], 0.0))


def string(text: str) -> Any:
    return T[STRING](data=text)


def float64(value: float) -> Any:
    return T[FLOAT64](data=float(value))


def key_values(numbers: dict[str, object]) -> list[Any]:
    return [T["diagnostic_msgs/msg/KeyValue"](key=k, value=str(v)) for k, v in numbers.items()]


def diagnostics(t: float, statuses: list[tuple[int, str, str, dict[str, object]]]) -> Any:
    """``diagnostic_msgs/msg/DiagnosticArray`` from ``(level, name, message, values)``."""
    status = T["diagnostic_msgs/msg/DiagnosticStatus"]
    return T[DIAGNOSTIC_ARRAY](header=header(t, ""), status=[
        status(level=level, name=name, message=message, hardware_id="vigia",
               values=key_values(values))
        for level, name, message, values in statuses])


def path_points(msg: Any) -> np.ndarray:
    """The ``(N, 2)`` points of a ``nav_msgs/msg/Path``."""
    return np.array([[p.pose.position.x, p.pose.position.y] for p in msg.poses],
                    dtype=np.float64).reshape(-1, 2)
