"""ROS 2 messages to and from vigia's values, with the ``rosbags`` type store (no ROS needed).

Times are seconds as floats in vigia and ``builtin_interfaces/msg/Time`` (or integer nanoseconds
for bag timestamps) in ROS; poses are planar: ``theta`` is the yaw of the quaternion. Every
builder takes ``types``, a lookup from a type name (``"nav_msgs/msg/Odometry"``) to its class:
the ``rosbags`` store by default, rclpy's generated classes for the live node
(:class:`vigia.ros2.env.RclpyTypes`); the readers work on either kind of message.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from vigia.core.telemetry import Telemetry
from vigia.extras import require
from vigia.monitors.geometry import compose
from vigia.supervisor.trace import StepRecord

_typesys = require("ros", "rosbags.typesys")
Stores, get_typestore = _typesys.Stores, _typesys.get_typestore

#: The type store vigia reads and writes with: ROS 2 Humble's standard messages.
TYPESTORE = get_typestore(Stores.ROS2_HUMBLE)
T: Mapping[str, Any] = TYPESTORE.types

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


def stamp(t: float, types: Mapping[str, Any] = T) -> Any:
    ns = nanoseconds(t)
    return types["builtin_interfaces/msg/Time"](sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def seconds(time_msg: Any) -> float:
    return time_msg.sec + time_msg.nanosec * 1e-9


def header(t: float, frame: str, types: Mapping[str, Any] = T) -> Any:
    return types["std_msgs/msg/Header"](stamp=stamp(t, types), frame_id=frame)


def yaw(q: Any) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def pose(x: float, y: float, theta: float, types: Mapping[str, Any] = T) -> Any:
    """A planar pose as ``geometry_msgs/msg/Pose``."""
    return types["geometry_msgs/msg/Pose"](
        position=types["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
        orientation=types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=math.sin(theta / 2),
                                                      w=math.cos(theta / 2)))


def twist(v: float, w: float, types: Mapping[str, Any] = T) -> Any:
    """Forward and turning speed as ``geometry_msgs/msg/Twist``."""
    vec = types["geometry_msgs/msg/Vector3"]
    return types["geometry_msgs/msg/Twist"](linear=vec(x=v, y=0.0, z=0.0),
                                        angular=vec(x=0.0, y=0.0, z=w))


def odometry(s: Telemetry, frame: str = "map", types: Mapping[str, Any] = T) -> Any:
    """The sample's pose estimate and measured speeds as ``nav_msgs/msg/Odometry``."""
    cov = np.zeros(36)
    return types[ODOMETRY](
        header=header(s.t, frame, types), child_frame_id="base_link",
        pose=types["geometry_msgs/msg/PoseWithCovariance"](
            pose=pose(s.x, s.y, s.theta, types), covariance=cov),
        twist=types["geometry_msgs/msg/TwistWithCovariance"](
            twist=twist(s.v, s.w, types), covariance=cov.copy()))


def command(s: Telemetry, types: Mapping[str, Any] = T) -> Any:
    """The sample's commanded speeds as ``geometry_msgs/msg/Twist``."""
    return twist(s.v_cmd, s.w_cmd, types)


def plan(t: float, path: np.ndarray, frame: str = "map", types: Mapping[str, Any] = T) -> Any:
    """A plan ``(N, 2)`` as ``nav_msgs/msg/Path`` (its poses share one header and heading: a
    message is copied when it is written)."""
    head, point = header(t, frame, types), types["geometry_msgs/msg/Point"]
    pose_type, stamped = types["geometry_msgs/msg/Pose"], types[POSE_STAMPED]
    level = types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)
    return types[PATH](header=head, poses=[
        stamped(header=head, pose=pose_type(position=point(x=x, y=y, z=0.0), orientation=level))
        for x, y in np.asarray(path, dtype=np.float64).tolist()])


def goal(t: float, xy: tuple[float, float], frame: str = "map",
         types: Mapping[str, Any] = T) -> Any:
    """A goal as ``geometry_msgs/msg/PoseStamped``."""
    return types[POSE_STAMPED](header=header(t, frame, types),
                               pose=pose(xy[0], xy[1], 0.0, types))


def string(text: str, types: Mapping[str, Any] = T) -> Any:
    return types[STRING](data=text)


def float64(value: float) -> Any:
    return T[FLOAT64](data=float(value))


#: ``diagnostic_msgs/msg/DiagnosticStatus`` levels.
OK, WARN, ERROR = 0, 1, 2

Status = tuple[int, str, str, dict[str, object]]


def step_statuses(record: StepRecord, monitors: list[str]) -> list[Status]:
    """A step as diagnostic statuses ``(level, name, message, values)``: one per monitor (WARN
    with why it fired, or OK), the belief (each component's probability) and the decision."""
    fired = {s.monitor: s for s in record.symptoms}
    statuses: list[Status] = [
        (WARN, f"vigia/monitor/{name}", fired[name].why, dict(fired[name].numbers))
        if name in fired else (OK, f"vigia/monitor/{name}", "no symptom", {})
        for name in monitors]
    statuses.append((OK, "vigia/belief", ", ".join(f"{n} {p:.3f}" for n, p in record.top_states),
                     {k: round(p, 6) for k, p in record.marginals.items()}))
    statuses.append((OK, "vigia/decision", f"{record.next_action}: {record.reason}",
                     {"action": record.action, "observation": record.observation,
                      "ended_by": record.ended_by, "next_action": record.next_action}))
    return statuses


def key_values(numbers: dict[str, object], types: Mapping[str, Any] = T) -> list[Any]:
    return [types["diagnostic_msgs/msg/KeyValue"](key=k, value=str(v))
            for k, v in numbers.items()]


def diagnostics(t: float, statuses: list[Status],
                types: Mapping[str, Any] = T) -> Any:
    """``diagnostic_msgs/msg/DiagnosticArray`` from ``(level, name, message, values)``."""
    status = types["diagnostic_msgs/msg/DiagnosticStatus"]
    return types[DIAGNOSTIC_ARRAY](header=header(t, "", types), status=[
        status(level=level, name=name, message=message, hardware_id="vigia",
               values=key_values(values, types))
        for level, name, message, values in statuses])


Pose = tuple[float, float, float]


def planar(msg: Any) -> Pose:
    """A ``geometry_msgs/msg/Pose`` as ``(x, y, yaw)``."""
    return (msg.position.x, msg.position.y, yaw(msg.orientation))


def inverse(a: Pose) -> Pose:
    c, s = math.cos(a[2]), math.sin(a[2])
    return (-c * a[0] - s * a[1], s * a[0] - c * a[1], -a[2])


class OdomToMap:
    """The map-to-odom correction as the latest pose estimate makes it (what AMCL's transform
    does): :meth:`to_map` carries each odometry pose into the map frame by the correction the
    latest estimate made to the odometry pose of its time; the odometry frame until one came."""

    def __init__(self) -> None:
        self._odom: Pose | None = None
        self._correction: Pose | None = None

    @property
    def corrected(self) -> bool:
        return self._correction is not None

    def estimate(self, pose: Pose) -> None:
        """A map-frame estimate of the robot, for the odometry pose last seen."""
        if self._odom is not None:
            self._correction = compose(pose, inverse(self._odom))

    def to_map(self, odom: Pose) -> Pose:
        self._odom = odom
        return odom if self._correction is None else compose(self._correction, odom)


def path_points(msg: Any) -> np.ndarray:
    """The ``(N, 2)`` points of a ``nav_msgs/msg/Path``."""
    return np.array([[p.pose.position.x, p.pose.position.y] for p in msg.poses],
                    dtype=np.float64).reshape(-1, 2)
