"""Bags written by the tests with rosbags, as a Nav2 robot would record them."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from rosbags.typesys.msg import get_types_from_msg

from vigia.monitors.geometry import compose
from vigia.ros import messages as m
from vigia.ros.messages import inverse
from vigia.supervisor import Telemetry

POSE_COV = "geometry_msgs/msg/PoseWithCovarianceStamped"
#: A message type no ROS distribution has.
BLOB = "acme_msgs/msg/Blob"


def typestore():  # type: ignore[no-untyped-def]
    store = get_typestore(Stores.ROS2_HUMBLE)
    store.register(get_types_from_msg("uint8[] data\nstring note\n", BLOB))
    return store


def corridor_samples(seconds: float = 40.0, block_at: float = 4.0) -> list[Telemetry]:
    """A robot driving along x at 0.3 m/s until a blockage at ``block_at`` holds it, wiggling."""
    out = []
    goal, path = (10.0, 0.0), np.array([[0.0, 0.0], [10.0, 0.0]])
    for k in range(round(seconds * 10) + 1):
        t = k / 10
        x = min(block_at, 0.3 * t)
        y = 0.3 * math.sin(t) if x >= block_at else 0.0
        out.append(Telemetry(t, x, y, 0.1, 0.3, 0.0, 0.3, 0.0, path, goal))
    return out


def write(path: Path, samples: Sequence[Telemetry], *, storage: str = "mcap",
          odom: str = "/odom", odom_type: str = m.ODOMETRY, cmd_vel: str | None = "/cmd_vel",
          plan: str | None = "/plan", goal: str | None = "/goal_pose",
          stamp_offset: Callable[[float], float] = lambda t: 0.0, blob: bool = False,
          stamped_cmd: bool = False, map_to_odom: tuple[float, float, float] | None = None,
          amcl: bool = True) -> Path:
    """A bag of ``samples`` on Nav2's topics (``None`` leaves a topic out). Header stamps are
    ``t + stamp_offset(t)``, log times ``t``. With ``map_to_odom`` the odometry is in frame
    ``odom``, that transform away from the samples' map poses, and (if ``amcl``) AMCL publishes
    the map pose on ``/amcl_pose`` at every tenth sample from the fourth."""
    store = typestore()
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        def conn(topic: str | None, kind: str):  # type: ignore[no-untyped-def]
            return writer.add_connection(topic, kind, typestore=store) if topic else None

        cmd_type = m.TWIST_STAMPED if stamped_cmd else m.TWIST
        c_odom, c_cmd = conn(odom, odom_type), conn(cmd_vel, cmd_type)
        c_plan, c_goal = conn(plan, m.PATH), conn(goal, m.POSE_STAMPED)
        c_blob = conn("/acme/blob", BLOB) if blob else None
        c_amcl = conn("/amcl_pose", POSE_COV) if map_to_odom and amcl else None
        for k, s in enumerate(samples):
            ns = m.nanoseconds(s.t)
            if k == 0 and c_plan is not None and s.path is not None:
                writer.write(c_plan, ns, store.serialize_cdr(m.plan(s.t, s.path), m.PATH))
            if k == 0 and c_goal is not None and s.goal is not None:
                writer.write(c_goal, ns, store.serialize_cdr(m.goal(s.t, s.goal), m.POSE_STAMPED))
            if c_cmd is not None:
                cmd = m.command(s)
                if stamped_cmd:
                    cmd = store.types[cmd_type](header=m.header(s.t, "base_link"), twist=cmd)
                writer.write(c_cmd, ns, store.serialize_cdr(cmd, cmd_type))
            if c_blob is not None:
                blob_msg = store.types[BLOB](data=np.zeros(3, dtype=np.uint8), note="x")
                writer.write(c_blob, ns, store.serialize_cdr(blob_msg, BLOB))
            x, y, theta = s.x, s.y, s.theta
            if map_to_odom is not None:
                x, y, theta = compose(inverse(map_to_odom), (s.x, s.y, s.theta))
            stamped = Telemetry(s.t + stamp_offset(s.t), x, y, theta, s.v, s.w, s.v_cmd, s.w_cmd)
            if c_amcl is not None and k % 10 == 3:
                estimate = store.types[POSE_COV](
                    header=m.header(s.t, "map"), pose=store.types[
                        "geometry_msgs/msg/PoseWithCovariance"](
                        pose=m.goal(s.t, (s.x, s.y)).pose, covariance=np.zeros(36)))
                estimate.pose.pose.orientation.z = math.sin(s.theta / 2)
                estimate.pose.pose.orientation.w = math.cos(s.theta / 2)
                writer.write(c_amcl, ns, store.serialize_cdr(estimate, POSE_COV))
            frame = "map" if map_to_odom is None else "odom"
            if odom_type == m.ODOMETRY:
                writer.write(c_odom, ns, store.serialize_cdr(m.odometry(stamped, frame),
                                                             m.ODOMETRY))
            else:
                blob_msg = store.types[odom_type](data=np.zeros(1, dtype=np.uint8), note="")
                writer.write(c_odom, ns, store.serialize_cdr(blob_msg, odom_type))
    return path


@pytest.fixture
def write_bag() -> Callable[..., Path]:
    return write


@pytest.fixture
def corridor_telemetry() -> Callable[..., list[Telemetry]]:
    return corridor_samples
