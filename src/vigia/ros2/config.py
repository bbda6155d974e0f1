"""The live node's settings: the ``[ros.*]`` tables of a vigia config, with Nav2's defaults.

Every name, QoS, rate and time limit the node uses is here, defaulting to what a stock Nav2 robot
has (topic and service names of nav2_bringup, the QoS of the Nav2 servers' publishers); a key
that is not one of them is refused with a did-you-mean. ROS remapping (``--ros-args -r
/odom:=/robot/odom``) applies on top of these names as everywhere in ROS.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from vigia.core.config import check_keys, read_config
from vigia.errors import ConfigError


@dataclass(frozen=True)
class Topics:
    """Topic names. Read: ``odom`` (nav_msgs/Odometry), ``plan`` (nav_msgs/Path), ``pose``
    (AMCL's geometry_msgs/PoseWithCovarianceStamped), ``cmd_vel`` (geometry_msgs/Twist, the
    commanded speeds), ``scan`` (sensor_msgs/LaserScan), ``goal`` (geometry_msgs/PoseStamped),
    ``status`` (action_msgs/GoalStatusArray of NavigateToPose), ``clock`` (rosgraph_msgs/Clock,
    with ``use_sim_time``), ``tasks`` (std_msgs/String, JSON: a robot that reports its task list
    and their endings, as the bench does). Written: ``drive`` (Move Away's and Go Opening's own
    commands), ``initial_pose``, ``blocked`` (nav_msgs/OccupancyGrid: New Path's keepout mask),
    ``diagnostics``, ``decision`` (std_msgs/String, JSON), ``heartbeat`` (rosgraph_msgs/Clock:
    with ``use_sim_time``, the robot time each tick waits for; a simulator in lockstep steps no
    further, as ``vigia bench serve --lockstep`` does)."""

    odom: str = "/odom"
    plan: str = "/plan"
    pose: str = "/amcl_pose"
    cmd_vel: str = "/cmd_vel"
    scan: str = "/scan"
    goal: str = "/goal_pose"
    status: str = "/navigate_to_pose/_action/status"
    clock: str = "/clock"
    tasks: str = "/vigia/tasks"
    drive: str = "/cmd_vel"
    initial_pose: str = "/initialpose"
    blocked: str = "/vigia/keepout_mask"
    diagnostics: str = "/diagnostics"
    decision: str = "/vigia/decision"
    heartbeat: str = "/vigia/heartbeat"


@dataclass(frozen=True)
class Services:
    """Service names: AMCL's global reinitialization (std_srvs/Empty), NavigateToPose's cancel
    (action_msgs/CancelGoal), and the Trigger the operator calls when Send Help is done."""

    reinitialize: str = "/reinitialize_global_localization"
    cancel: str = "/navigate_to_pose/_action/cancel_goal"
    help_done: str = "/vigia/help_done"


@dataclass(frozen=True)
class QoS:
    """One topic's QoS: ``reliability`` (reliable | best_effort), ``durability`` (volatile |
    transient_local), ``depth``."""

    reliability: str = "reliable"
    durability: str = "volatile"
    depth: int = 10

    def __post_init__(self) -> None:
        if self.reliability not in ("reliable", "best_effort"):
            raise ConfigError(f"reliability must be reliable or best_effort, got "
                              f"{self.reliability!r}")
        if self.durability not in ("volatile", "transient_local"):
            raise ConfigError(f"durability must be volatile or transient_local, got "
                              f"{self.durability!r}")
        if isinstance(self.depth, bool) or not isinstance(self.depth, int) or self.depth < 1:
            raise ConfigError(f"depth must be a positive integer, got {self.depth!r}")


_SENSOR = QoS("best_effort", "volatile", 10)
_STREAM = QoS("best_effort", "volatile", 50)  # every sample counts: room for a busy second
_LATCHED = QoS("reliable", "transient_local", 1)
#: Subscriptions read best effort where the publisher may be either (a best-effort reader takes
#: a reliable writer too), odometry and commands with a deeper queue; the action status and the
#: task list are latched, as rcl_action's status publisher and Nav2's costmap filter masks are.
DEFAULT_QOS: Mapping[str, QoS] = {
    "odom": _STREAM, "plan": _SENSOR, "pose": _SENSOR, "cmd_vel": _STREAM, "scan": _SENSOR,
    "clock": _SENSOR, "goal": QoS(), "status": _LATCHED, "tasks": _LATCHED, "drive": QoS(),
    "initial_pose": QoS(), "blocked": _LATCHED, "diagnostics": QoS(), "decision": QoS(),
    "heartbeat": _SENSOR,
}


@dataclass(frozen=True)
class Timeouts:
    """Time limits, seconds. ``robot``: wall time with no message from the robot after which it
    is gone (the run stops); ``startup``: wall time to wait for its first odometry; ``service``:
    robot time for a service to answer; ``plan``: robot time New Path waits for a new plan;
    ``clock_back``: how far the clock may step back (a late /clock) before the run stops;
    ``command``: age after which the robot takes a drive command as stale (Nav2's
    ``cmd_vel_timeout`` of the velocity smoother, 1 s); ``settle``: on a simulated clock, wall
    time a tick waits for the odometry stamped with its time."""

    robot: float = 3.0
    startup: float = 30.0
    service: float = 5.0
    plan: float = 5.0
    clock_back: float = 0.5
    command: float = 1.0
    settle: float = 1.0


@dataclass(frozen=True)
class Actions:
    """How the node carries out the recoveries (defaults: the bench's behaviors).

    ``relocalize``: ``reinitialize`` (AMCL's global reinitialization) or ``initial_pose`` (the
    current estimate on /initialpose with ``initial_pose_spread`` standard deviations, m and rad).
    Move Away backs off ``back_off`` m at ``back_off_speed`` and turns ``turn_away`` rad towards
    the freer side of the scan (for a robot ``robot_radius`` m round); Go Opening follows the
    plan at ``go_speed`` for at most ``go_time`` s, through (BO) once ``go_pass`` m further along
    it. Both stop for anything in the scan nearer
    than ``stop_distance`` m in the way. New Path marks a disc of ``block_radius`` m
    ``block_ahead`` m ahead of the blockage on the plan (cells of ``block_resolution`` m), waits
    ``block_settle`` s for the costmap to take it and sends the goal again; ALT when a new plan
    keeps out of the disc. The drive commands go out once a supervisor tick."""

    relocalize: str = "reinitialize"
    robot_radius: float = 0.25
    initial_pose_spread: tuple[float, float] = (0.5, 0.5)
    stop_distance: float = 0.35
    back_off: float = 0.6
    back_off_speed: float = 0.2
    turn_away: float = math.radians(90)
    move_away_time: float = 15.0
    go_speed: float = 0.2
    go_pass: float = 1.0
    go_time: float = 12.0
    go_lookahead: float = 0.6
    block_ahead: float = 0.4
    block_radius: float = 0.8
    block_resolution: float = 0.05
    block_settle: float = 0.5

    def __post_init__(self) -> None:
        if self.relocalize not in ("reinitialize", "initial_pose"):
            raise ConfigError(f"relocalize must be reinitialize or initial_pose, got "
                              f"{self.relocalize!r}")


@dataclass(frozen=True)
class RosConfig:
    """All of the node's settings (``[ros]``: ``node`` name and map ``frame``)."""

    node: str = "vigia"
    frame: str = "map"
    topics: Topics = field(default_factory=Topics)
    services: Services = field(default_factory=Services)
    qos: Mapping[str, QoS] = field(default_factory=lambda: dict(DEFAULT_QOS))
    timeouts: Timeouts = field(default_factory=Timeouts)
    actions: Actions = field(default_factory=Actions)

    @staticmethod
    def from_table(table: Mapping[str, object], source: str = "<config>") -> RosConfig:
        """The settings of a parsed config's ``[ros]`` table (defaults where absent)."""
        section = _section(table, "ros", source)
        where = f"{source}: [ros]"
        check_keys(section, ("node", "frame", "topics", "services", "qos", "timeouts", "actions"),
               where)
        qos = dict(DEFAULT_QOS)
        for name, spec in _section(section, "qos", where).items():
            check_keys({name: None}, list(DEFAULT_QOS), f"{where}.qos")
            qos[name] = _build(QoS, spec, f"{where}.qos.{name}", qos[name])
        return RosConfig(
            node=str(_typed(section.get("node", "vigia"), "vigia", f"{where}.node")),
            frame=str(_typed(section.get("frame", "map"), "map", f"{where}.frame")),
            qos=qos,
            topics=_build(Topics, section.get("topics", {}), f"{where}.topics", Topics()),
            services=_build(Services, section.get("services", {}), f"{where}.services",
                            Services()),
            timeouts=_build(Timeouts, section.get("timeouts", {}), f"{where}.timeouts",
                            Timeouts()),
            actions=_build(Actions, section.get("actions", {}), f"{where}.actions", Actions()))

    @staticmethod
    def load(path: str | Path | None = None) -> RosConfig:
        """The settings in the config file ``path`` (the defaults when ``None``)."""
        return RosConfig.from_table(*read_config(path))


def _section(table: Mapping[str, object], key: str, where: str) -> Mapping[str, Any]:
    body = table.get(key, {})
    if not isinstance(body, Mapping):
        raise ConfigError(f"{where}: {key!r} must be a table, got {body!r}")
    return body


def _build(cls: type, body: object, where: str, default: Any) -> Any:
    """``default`` with the keys of the TOML table ``body`` (known keys only, each of the
    default's type)."""
    if not isinstance(body, Mapping):
        raise ConfigError(f"{where} must be a table, got {body!r}")
    names = [f.name for f in fields(cls)]
    check_keys(body, names, where)
    values = {n: getattr(default, n) for n in names}
    values.update({n: _typed(v, values[n], f"{where}.{n}") for n, v in body.items()})
    try:
        return cls(**values)
    except ConfigError as error:
        raise ConfigError(f"{where}: {error}") from None


def _typed(value: object, default: object, where: str) -> object:
    """``value`` checked against the type of ``default`` (a float field takes an int)."""
    if isinstance(default, bool) or isinstance(value, bool):
        ok = isinstance(value, bool) and isinstance(default, bool)
    elif isinstance(default, float):
        ok = isinstance(value, int | float) and math.isfinite(value) and value >= 0
        value = float(value) if ok else value  # type: ignore[arg-type]
    elif isinstance(default, int):
        ok = isinstance(value, int)
    elif isinstance(default, tuple):
        ok = isinstance(value, list) and len(value) == len(default) and all(
            isinstance(v, int | float) and not isinstance(v, bool) and v >= 0 for v in value)
        value = tuple(float(v) for v in value) if ok else value  # type: ignore[union-attr]
    else:
        ok = isinstance(value, type(default))
    if not ok:
        kind = ("a number >= 0" if isinstance(default, float) else
                f"a list of {len(default)} numbers >= 0" if isinstance(default, tuple) else
                type(default).__name__)
        raise ConfigError(f"{where} must be {kind}, got {value!r}")
    return value
