"""Bringing up ROS 2 from the pip wheels (``vigia[ros2]``): imports, middleware, contexts.

The wheels need no ROS install and no sourced setup script: their ``.pth`` hook puts the bundled
libraries on the loader path when the interpreter starts. What a sourced install would set, vigia
sets here before the first ``rclpy`` import: the middleware (``RMW_IMPLEMENTATION``, Fast DDS,
the one the wheels bring). Discovery and the domain stay the user's (``ROS_DOMAIN_ID``,
``ROS_AUTOMATIC_DISCOVERY_RANGE``); :func:`localhost_environment` is the environment the tests
and benchmarks give each process so that runs side by side never see each other.
"""

from __future__ import annotations

import fcntl
import itertools
import os
import signal
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import FrameType
from typing import IO, Any

from vigia.errors import VigiaError
from vigia.extras import require

#: The middleware the wheels ship.
RMW = "rmw_fastrtps_cpp"

#: A Fast DDS profile that opens no transport but the loopback interface and shared memory.
LOCALHOST_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>vigia_loopback</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>vigia_shm</transport_id>
      <type>SHM</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="vigia_localhost" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>vigia_loopback</transport_id>
        <transport_id>vigia_shm</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
"""


class Ros2Error(VigiaError):
    """ROS 2 cannot be used here (the extra is missing, the middleware failed to start)."""


def rclpy() -> Any:
    """The ``rclpy`` module, with the middleware chosen; a
    :class:`~vigia.extras.MissingExtraError` naming the extra when the wheels are missing."""
    os.environ.setdefault("RMW_IMPLEMENTATION", RMW)
    return require("ros2", "rclpy")


class RclpyTypes(Mapping[str, Any]):
    """rclpy's generated message classes by ROS type name (``"nav_msgs/msg/Odometry"``), the
    lookup :mod:`vigia.ros.messages` builds with."""

    def __init__(self) -> None:
        self._found: dict[str, Any] = {}  # every message built looks its types up: keep them

    def __getitem__(self, name: str) -> Any:
        found = self._found.get(name)
        if found is not None:
            return found
        package, kind, type_name = name.split("/")
        module = require("ros2", f"{package}.{kind}")
        if not hasattr(module, type_name):
            raise Ros2Error(f"no ROS 2 type {name} in the installed {package}")
        self._found[name] = found = getattr(module, type_name)
        return found

    def __iter__(self):  # type: ignore[no-untyped-def]
        return iter(())

    def __len__(self) -> int:
        return 0


TYPES = RclpyTypes()


def ros_type(name: str) -> Any:
    """The rclpy class of ROS type ``name`` (``"std_srvs/srv/Trigger"``)."""
    return TYPES[name]


def start(args: Sequence[str] = (), *, name: str, domain_id: int | None = None,
          signals: bool = True) -> tuple[Any, Any]:
    """A fresh rclpy context and a node ``name`` in it, with the ROS arguments ``args``
    (``--ros-args -r /odom:=/robot/odom -p use_sim_time:=true``). With ``signals`` SIGTERM
    becomes a KeyboardInterrupt, as Ctrl-C is, so that a stopped node ends its run and trace
    cleanly."""
    rc = rclpy()
    from rclpy.signals import SignalHandlerOptions

    context = rc.Context()
    try:
        rc.init(args=["vigia", *args], context=context, domain_id=domain_id,
                signal_handler_options=SignalHandlerOptions.NO)
        node = rc.create_node(name, context=context)
    except Exception as error:  # the middleware's own exceptions
        raise Ros2Error(f"ROS 2 failed to start: {type(error).__name__}: {error}") from None
    if signals:
        signal.signal(signal.SIGTERM, _interrupt)
    return context, node


def _interrupt(signum: int, frame: FrameType | None) -> None:
    raise KeyboardInterrupt


def shutdown(context: Any, node: Any) -> None:
    """Destroy ``node`` and shut ``context`` down (idempotent)."""
    try:
        node.destroy_node()
    finally:
        if context.ok():
            context.shutdown()


def localhost_environment(domain_id: int, base: Mapping[str, str] | None = None,
                          folder: str | Path | None = None) -> dict[str, str]:
    """``base`` (this process's environment) set for a ROS 2 process that talks only to
    processes on this machine in domain ``domain_id``: discovery on localhost, Fast DDS on the
    loopback interface and shared memory, logs in ``folder`` (a new temporary one)."""
    folder = Path(folder or tempfile.mkdtemp(prefix="vigia-ros2-"))
    folder.mkdir(parents=True, exist_ok=True)
    profile = folder / "fastdds-localhost.xml"
    profile.write_text(LOCALHOST_PROFILE, encoding="utf-8")
    env = dict(os.environ if base is None else base)
    env.update({"ROS_DOMAIN_ID": str(domain_id), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
                "FASTDDS_DEFAULT_PROFILES_FILE": str(profile), "RMW_IMPLEMENTATION": RMW,
                "ROS_LOG_DIR": str(folder / "log")})
    return env


#: Claims made by this process: each starts its search elsewhere, so that a domain just given
#: back (whose participants may linger a moment) is not the next one taken.
_CLAIMS = itertools.count()


def claim_domain(first: int | None = None) -> tuple[int, IO[str]]:
    """A ROS domain id (1..101) that no other vigia process on this machine holds, and the open
    lock file that holds it until closed; the search starts from ``first`` (default: from the
    pid, further on at each claim). Fast DDS maps each domain to its own ports (ids above 101
    reach the ephemeral ones)."""
    start = os.getpid() + 7 * next(_CLAIMS) if first is None else first
    for k in range(101):
        domain = 1 + (start + k) % 101
        lock = open(Path(tempfile.gettempdir()) / f"vigia-ros2-domain-{domain}.lock", "w")  # noqa: SIM115
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            lock.close()
            continue
        return domain, lock
    raise Ros2Error("every ROS domain id 1..101 is held by another vigia process on this machine")
