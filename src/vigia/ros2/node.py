"""The supervisor on a live ROS 2 robot running Nav2: a clock, an adapter and a sink over rclpy.

:class:`RosClock` is the supervisor's time: the robot's ``/clock`` with ``use_sim_time`` (a
simulation, the bench), else ROS time; every wait in it is bounded. :class:`RosAdapter` is the
:class:`~vigia.supervisor.Adapter`: it builds one telemetry sample per odometry message (pose
carried into the map frame by AMCL's estimate, the last command, plan and goal) and carries out
the paper's actions through Nav2's interfaces (see :class:`~vigia.ros2.config.Actions`):

- FP: (re)send the goal on ``/goal_pose`` after a recovery (bt_navigator takes goals there);
- NP: mark the blockage ahead in a keepout mask, send the goal again; ALT once a new plan keeps
  out of it;
- RL: AMCL's ``/reinitialize_global_localization`` (or the estimate on ``/initialpose``); done at
  AMCL's next pose;
- MA, GO: the node's own velocity commands, with a stop distance from the scan;
- SH: an ERROR diagnostic until the operator calls the ``help_done`` Trigger;
- GU: NavigateToPose's ``cancel_goal``.

:class:`DecisionPublisher` is the sink that publishes ``/diagnostics`` and ``/vigia/decision``
every step. A robot that stops talking, a clock that steps back, a service that never answers:
each ends in a typed :class:`~vigia.supervisor.AdapterError` (the run stops, its trace whole) or a
bounded wait whose outcome says so.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from vigia.decision import solved_decisor
from vigia.formats import load_model
from vigia.monitors import build_monitors, load_monitors
from vigia.monitors.config import read_config
from vigia.monitors.geometry import MARGIN, distance_along, freer_side, point_ahead, wrap_angle
from vigia.ros import messages as m
from vigia.ros2.config import QoS, RosConfig
from vigia.ros2.env import TYPES, rclpy, ros_type, shutdown, start
from vigia.supervisor import (
    ActionOutcome,
    AdapterError,
    JsonlTrace,
    StepRecord,
    StopReason,
    Supervisor,
    SupervisorConfig,
    Telemetry,
    read_trace,
)
from vigia.supervisor.loop import recoveries

NAN = float("nan")
#: Stamps travel in whole nanoseconds: a tick at 2.9000000000000004 s is reached at 2.9 s.
_EPSILON = 1e-6
#: Odometry stamped within this many seconds before a tick is flowing: the tick waits for more.
_FLOWING = 0.5
#: At most this many callbacks run after the clock reaches a tick (the messages of that instant).
_DRAIN = 50
#: Wall seconds of one wait for callbacks on a simulated clock. Always the same: rclpy's executor
#: reuses its wait set (every entity of the node) while the arguments stay the same, and runs
#: every callback ready in one wait; a new timeout each call would build it anew per message.
_POLL = 0.05
#: While a tick waits on a simulated clock it sends its heartbeat again this often (wall s).
_BEAT = 0.25


class RobotGoneError(AdapterError):
    """No message from the robot for longer than ``timeouts.robot``: it stopped or crashed."""


class ClockJumpError(AdapterError):
    """The robot's clock stepped back (a restarted simulation): the run cannot go on."""


class RobotNotFoundError(AdapterError):
    """The robot never sent its odometry within ``timeouts.startup``."""


def qos_profile(spec: QoS) -> Any:
    """An rclpy QoS profile from a config entry."""
    rclpy()
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=spec.depth,
        reliability=(ReliabilityPolicy.RELIABLE if spec.reliability == "reliable"
                     else ReliabilityPolicy.BEST_EFFORT),
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if spec.durability == "transient_local"
                    else DurabilityPolicy.VOLATILE))


def stamp_seconds(msg: Any) -> float:
    return m.seconds(msg.header.stamp)


class RosClock:
    """The supervisor's clock on a node: the robot's ``/clock`` when the node's ``use_sim_time``
    parameter is set, ROS (system) time otherwise. It spins the node while it waits; a wait for a
    clock that does not come ends after ``timeouts.robot`` wall seconds (the adapter then finds
    the robot gone)."""

    def __init__(self, node: Any, config: RosConfig) -> None:
        from rclpy.executors import SingleThreadedExecutor

        self.node, self.config = node, config
        self.executor = SingleThreadedExecutor(context=node.context)
        self.executor.add_node(node)
        self.sim = bool(node.get_parameter("use_sim_time").value)
        self._now: float | None = None
        #: ``(from, to)`` of the last backward step beyond ``timeouts.clock_back``.
        self.jumped_back: tuple[float, float] | None = None
        self.forward_jumps = 0
        #: Whether what the robot publishes for a time has come (the adapter says).
        self.settled: Callable[[float], bool] = lambda t: True
        #: Wall time (monotonic) of the last message of the robot, any topic, and their count.
        self.heard = time.monotonic()
        self.events = 0
        if self.sim:
            clock = ros_type("rosgraph_msgs/msg/Clock")
            node.create_subscription(clock, config.topics.clock, self._on_clock,
                                     qos_profile(config.qos["clock"]))
            self._heartbeat = node.create_publisher(clock, config.topics.heartbeat,
                                                    qos_profile(config.qos["heartbeat"]))

    def _on_clock(self, msg: Any) -> None:
        t = m.seconds(msg.clock)
        self.heard = time.monotonic()
        self.events += 1
        if self._now is not None and t < self._now:
            if t < self._now - self.config.timeouts.clock_back:
                self.jumped_back = (self._now, t)
                self._now = t
            return  # a late /clock: keep the newest
        if self._now is not None and t - self._now > 1.0:
            self.forward_jumps += 1
        self._now = t

    @property
    def started(self) -> bool:
        return not self.sim or self._now is not None

    def now(self) -> float:
        if not self.sim:
            return time.time()
        return 0.0 if self._now is None else self._now

    def spin(self, seconds: float = 0.0) -> None:
        """Run the node's callbacks for at most ``seconds`` of wall time."""
        self.executor.spin_once(timeout_sec=max(0.0, seconds))

    def drain(self) -> None:
        """Run the callbacks of what has arrived (at most ``_DRAIN``), without waiting."""
        for _ in range(_DRAIN):
            before = self.events
            self.spin(0.0)
            if self.events == before:
                return

    def _settle(self, t: float) -> None:
        """On a simulated clock, wait (``timeouts.settle`` wall seconds at most) for what the
        simulation published for time ``t`` (its odometry stamped ``t``) before the tick runs."""
        deadline = time.monotonic() + self.config.timeouts.settle
        while self.sim and not self.settled(t) and time.monotonic() < deadline:
            self.spin(_POLL)
        self.drain()

    def sleep_until(self, t: float) -> None:
        deadline = time.monotonic() + self.config.timeouts.robot
        beat = -math.inf
        while True:
            now = self.now()
            if now >= t - _EPSILON or self.jumped_back is not None:
                self.drain()
                self._settle(t)
                return
            left = deadline - time.monotonic()
            if left <= 0:
                return  # bounded: the adapter's next hook tells why
            if self.sim and time.monotonic() - beat >= _BEAT:
                # what this tick waits for (a simulator in lockstep steps up to it), again while
                # it waits: the heartbeat is best effort, a lost one must not stall the pair
                self._heartbeat.publish(ros_type("rosgraph_msgs/msg/Clock")(
                    clock=m.stamp(t, TYPES)))
                beat = time.monotonic()
            self.spin(_POLL if self.sim else min(left, t - now))


@dataclass
class _Scan:
    angles: np.ndarray
    ranges: np.ndarray
    range_max: float

    def points(self) -> np.ndarray:
        """Hit points ``(N, 2)`` in the robot frame (finite ranges only)."""
        ok = np.isfinite(self.ranges)
        r, a = self.ranges[ok], self.angles[ok]
        return np.column_stack([r * np.cos(a), r * np.sin(a)])


@dataclass
class _Running:
    """The recovery action in progress."""

    action: str
    t0: float
    phase: str = ""
    data: dict[str, Any] = field(default_factory=dict)
    future: Any = None
    early: ActionOutcome | None = None  # an outcome its start already had


class RosAdapter:
    """A Nav2 robot as the supervisor's :class:`~vigia.supervisor.Adapter`, on ``node``."""

    def __init__(self, node: Any, clock: RosClock, config: RosConfig) -> None:
        self.node, self.clock, self.config = node, clock, config
        topics, qos = config.topics, config.qos
        self._pending: list[Telemetry] = []
        self._frame = m.OdomToMap()
        self._cmd = (NAN, NAN)
        self._plan: np.ndarray | None = None  # the last plan with points (the actions')
        #: The last plan as it came, for the samples: empty (no points) says the planner found
        #: no path (the NVP monitor's symptom), ``None`` before any plan.
        self._published_plan: np.ndarray | None = None
        self._plan_count = 0
        self._goal_msg: Any = None
        self._goal_at = -math.inf  # when a new goal last came
        self._odom: tuple[float, float, float] | None = None  # raw, odometry frame
        self._pose: tuple[float, float, float] | None = None  # map frame
        self._pose_count = 0  # estimates received
        self._odom_t = -math.inf  # the stamp of the last odometry
        self._scan: _Scan | None = None
        self._goals: dict[bytes, tuple[int, float]] = {}  # goal id -> (status, accepted at)
        self._tasks: dict[str, Any] | None = None
        self._help_done = False
        self._running: _Running | None = None
        self._previous = "FP"
        self._blocked: list[tuple[float, float]] = []
        #: The adapter error that ended the run, if one did.
        self.failure: AdapterError | None = None
        msg = ros_type
        sub = node.create_subscription
        # Created in the order a sample's parts are taken in one round of callbacks: the command,
        # plan and estimate first, the odometry that makes the sample last.
        sub(msg("geometry_msgs/msg/Twist"), topics.cmd_vel, self._on_cmd,
            qos_profile(qos["cmd_vel"]))
        sub(msg("nav_msgs/msg/Path"), topics.plan, self._on_plan, qos_profile(qos["plan"]))
        sub(msg("geometry_msgs/msg/PoseStamped"), topics.goal, self._on_goal,
            qos_profile(qos["goal"]))
        sub(msg("geometry_msgs/msg/PoseWithCovarianceStamped"), topics.pose, self._on_pose,
            qos_profile(qos["pose"]))
        sub(msg("sensor_msgs/msg/LaserScan"), topics.scan, self._on_scan,
            qos_profile(qos["scan"]))
        sub(msg("action_msgs/msg/GoalStatusArray"), topics.status, self._on_status,
            qos_profile(qos["status"]))
        sub(msg("std_msgs/msg/String"), topics.tasks, self._on_tasks, qos_profile(qos["tasks"]))
        sub(msg("nav_msgs/msg/Odometry"), topics.odom, self._on_odom, qos_profile(qos["odom"]))
        # a tick waits for the odometry of its instant while odometry flows (not while silent)
        clock.settled = lambda t: not t - _FLOWING < self._odom_t < t - _EPSILON
        pub = node.create_publisher
        self._drive = pub(msg("geometry_msgs/msg/Twist"), topics.drive, qos_profile(qos["drive"]))
        self._goal_pub = pub(msg("geometry_msgs/msg/PoseStamped"), topics.goal,
                             qos_profile(qos["goal"]))
        self._initial_pose = pub(msg("geometry_msgs/msg/PoseWithCovarianceStamped"),
                                 topics.initial_pose, qos_profile(qos["initial_pose"]))
        self._blocked_pub = pub(msg("nav_msgs/msg/OccupancyGrid"), topics.blocked,
                                qos_profile(qos["blocked"]))
        self.diagnostics = pub(msg("diagnostic_msgs/msg/DiagnosticArray"), topics.diagnostics,
                               qos_profile(qos["diagnostics"]))
        self.decision = pub(msg("std_msgs/msg/String"), topics.decision,
                            qos_profile(qos["decision"]))
        services = config.services
        self._reinitialize = node.create_client(msg("std_srvs/srv/Empty"), services.reinitialize)
        self._cancel = node.create_client(msg("action_msgs/srv/CancelGoal"), services.cancel)
        node.create_service(msg("std_srvs/srv/Trigger"), services.help_done, self._on_help_done)

    # -- subscriptions ---------------------------------------------------------------------

    def _heard(self) -> None:
        self.clock.heard = time.monotonic()
        self.clock.events += 1

    def _on_odom(self, msg: Any) -> None:
        self._heard()
        self._odom_t = stamp_seconds(msg)
        self._odom = m.planar(msg.pose.pose)
        self._pose = x, y, theta = self._frame.to_map(self._odom)
        twist = msg.twist.twist
        self._pending.append(Telemetry(self._odom_t, x, y, theta, twist.linear.x,
                                       twist.angular.z, self._cmd[0], self._cmd[1],
                                       self._published_plan,
                                       self._goal_xy()))

    def _on_pose(self, msg: Any) -> None:
        self._heard()
        self._frame.estimate(m.planar(msg.pose.pose))
        self._pose_count += 1

    def _on_cmd(self, msg: Any) -> None:
        self._heard()
        self._cmd = (msg.linear.x, msg.angular.z)

    def _on_plan(self, msg: Any) -> None:
        self._heard()
        points = m.path_points(msg)
        self._published_plan = points
        self._plan = points if len(points) else None
        self._plan_count += 1

    def _on_goal(self, msg: Any) -> None:
        self._heard()
        if self._goal_msg is None or self._goal_xy() != (msg.pose.position.x,
                                                          msg.pose.position.y):
            self._goal_at = self.clock.now()
        self._goal_msg = msg

    def _on_scan(self, msg: Any) -> None:
        self._heard()
        ranges = np.asarray(msg.ranges, dtype=np.float64)
        ranges[(ranges < msg.range_min) | (ranges > msg.range_max)] = np.inf
        angles = msg.angle_min + msg.angle_increment * np.arange(len(ranges))
        self._scan = _Scan(angles, ranges, float(msg.range_max))

    def _on_status(self, msg: Any) -> None:
        self._heard()
        for status in msg.status_list:
            info = status.goal_info
            self._goals[bytes(info.goal_id.uuid)] = (status.status, m.seconds(info.stamp))

    def _on_tasks(self, msg: Any) -> None:
        self._heard()
        try:
            report = json.loads(msg.data)
        except json.JSONDecodeError:
            return  # not a task report vigia can read; the run goes on without one
        if isinstance(report, dict):
            self._tasks = report

    def _on_help_done(self, request: Any, response: Any) -> Any:
        running = self._running
        self._help_done = running is not None and running.action == "SH"
        response.success = self._help_done
        response.message = ("thank you; vigia takes over again" if self._help_done
                            else "vigia has not asked for help")
        return response

    # -- what the robot told ----------------------------------------------------------------

    def _goal_xy(self) -> tuple[float, float] | None:
        if self._goal_msg is not None:
            p = self._goal_msg.pose.position
            return (p.x, p.y)
        if self._plan is not None:
            return (float(self._plan[-1, 0]), float(self._plan[-1, 1]))
        return None

    def _current_goal(self) -> tuple[bytes, int] | None:
        """The latest NavigateToPose goal and its status."""
        if not self._goals:
            return None
        goal_id, (status, _) = max(self._goals.items(), key=lambda kv: kv[1][1])
        return goal_id, status

    @property
    def tasks(self) -> dict[str, Any] | None:
        """The robot's last task report (the bench sends one), ``None`` without."""
        return self._tasks

    def goal_endings(self) -> list[str]:
        """How each NavigateToPose goal the robot reported ended (``succeeded``, ``aborted``,
        ``canceled``), in the order they were accepted."""
        names = {4: "succeeded", 5: "canceled", 6: "aborted"}
        return [names[s] for s, _ in sorted(self._goals.values(), key=lambda v: v[1])
                if s in names]

    def _check(self) -> None:
        """Raise the typed error that ends the run when the robot is gone or its clock jumped."""
        if self.clock.jumped_back is not None:
            before, after = self.clock.jumped_back
            self.failure = ClockJumpError(
                f"the robot's clock {self.config.topics.clock} stepped back from {before:.3f} s "
                f"to {after:.3f} s (a restarted simulation?): start vigia again")
        silent = time.monotonic() - self.clock.heard
        if self.failure is None and silent > self.config.timeouts.robot:
            self.clock.drain()  # a busy supervisor is not a silent robot: read what is queued
            silent = time.monotonic() - self.clock.heard
        if self.failure is None and silent > self.config.timeouts.robot:
            self.failure = RobotGoneError(
                f"no message from the robot for {silent:.1f} s (wall; the limit is "
                f"timeouts.robot = {self.config.timeouts.robot:g} s): it stopped or crashed")
        if self.failure is not None:
            raise self.failure

    def wait_for_robot(self) -> None:
        """Wait (``timeouts.startup`` wall seconds at most) for the robot's first odometry and,
        with ``use_sim_time``, its clock."""
        deadline = time.monotonic() + self.config.timeouts.startup
        while not (self._pose is not None and self.clock.started):
            if time.monotonic() > deadline:
                missing = [t for t, ok in ((self.config.topics.odom, self._pose is not None),
                                           (self.config.topics.clock, self.clock.started))
                           if not ok]
                raise RobotNotFoundError(
                    f"nothing on {' and '.join(missing)} in {self.config.timeouts.startup:g} s: "
                    "is the robot running, in this ROS_DOMAIN_ID, with these topic names "
                    "(remap with --ros-args -r FROM:=TO)?")
            self.clock.spin(0.05)
        self.clock.heard = time.monotonic()

    # -- the Adapter hooks --------------------------------------------------------------------

    def reset(self, seed: int | None) -> None:
        """A live robot is where it is; samples from before the run are dropped."""
        self.clock.drain()
        self.clock.heard = time.monotonic()
        self._pending.clear()
        self._running, self._previous = None, "FP"

    def finished(self) -> bool:
        self._check()
        return bool(self._tasks and self._tasks.get("done"))

    def telemetry(self) -> list[Telemetry]:
        self._check()
        samples, self._pending = self._pending, []
        return samples

    def start(self, action: str) -> None:
        self._check()
        previous, self._previous = self._previous, action
        now = self.clock.now()
        if action == "FP":
            self._running = None
            if previous not in ("FP", "GU"):
                self._send_goal()
            return
        if action not in _STARTS:
            raise AdapterError(f"the ROS adapter has no action {action!r}; it carries out "
                               f"FP, {', '.join(_STARTS)}")
        self._running = run = _Running(action, now)
        _STARTS[action](self, run)
        # its first command goes out with the decision, as the bench's behaviors start at once
        run.early = _POLLS[action](self, run, 0.0)

    def poll_outcome(self) -> ActionOutcome | None:
        self._check()
        running = self._running
        if running is None:
            return ActionOutcome(note="no action runs")
        outcome, running.early = running.early, None
        if outcome is None:
            outcome = _POLLS[running.action](self, running, self.clock.now() - running.t0)
        if outcome is not None:
            self._hold()
            self._running = None
        return outcome

    def stop(self) -> None:
        if self._running is not None and self._running.action in ("MA", "GO", "RL", "NP", "SH"):
            self._hold()
        self._running = None

    # -- helpers for the actions ----------------------------------------------------------------

    def _publish_drive(self, v: float, w: float) -> None:
        """A velocity command for the base, once a tick while a recovery drives or holds it."""
        self._drive.publish(m.twist(float(v), float(w), TYPES))

    def _hold(self) -> None:
        """Hold the base still (a recovery that does not drive keeps Nav2 off the base)."""
        self._publish_drive(0.0, 0.0)

    def _send_goal(self) -> bool:
        """Send the task's goal again (Nav2 plans anew from where the robot is); not a goal that
        ended reached or cancelled since it came."""
        goal = self._goal_msg
        current = self._current_goal()
        if current is not None and current[1] in (4, 5) and \
                self._goals[current[0]][1] >= self._goal_at:
            return False
        if goal is None:
            xy = self._goal_xy()
            if xy is None:
                return False
            goal = m.goal(self.clock.now(), xy, self.config.frame, TYPES)
        goal.header.stamp = m.stamp(self.clock.now(), TYPES)
        self._goal_pub.publish(goal)
        return True

    def _clearance(self, forward: bool) -> float:
        """The free distance in the robot's lane ahead (or behind), from the scan."""
        if self._scan is None:
            return math.inf
        pts = self._scan.points()
        half = self.config.actions.stop_distance
        ahead = pts[:, 0] if forward else -pts[:, 0]
        lane = (ahead > 0) & (np.abs(pts[:, 1]) < half)
        return float(ahead[lane].min()) if lane.any() else math.inf

    def _freer_side(self) -> float:
        """+1 for left, -1 for right: the side where the scan has more room."""
        if self._scan is None:
            return 1.0
        return freer_side(self._scan.points(), self.config.actions.robot_radius + MARGIN,
                          self._scan.range_max)

    def _mask(self) -> Any:
        """The keepout mask (nav_msgs/OccupancyGrid) of the blockages marked for this goal."""
        spec, grid = self.config.actions, ros_type("nav_msgs/msg/OccupancyGrid")()
        res, r = spec.block_resolution, spec.block_radius
        grid.header = m.header(self.clock.now(), self.config.frame, TYPES)
        grid.info.resolution = float(res)
        if not self._blocked:
            grid.info.width = grid.info.height = 1
            grid.data = [0]
            return grid
        centres = np.array(self._blocked)
        lo = centres.min(axis=0) - r
        size = np.ceil((centres.max(axis=0) + r - lo) / res).astype(int) + 1
        xs = lo[0] + (np.arange(size[0]) + 0.5) * res
        ys = lo[1] + (np.arange(size[1]) + 0.5) * res
        gx, gy = np.meshgrid(xs, ys)
        inside = np.zeros(gx.shape, dtype=bool)
        for cx, cy in centres:
            inside |= np.hypot(gx - cx, gy - cy) <= r
        grid.info.width, grid.info.height = int(size[0]), int(size[1])
        grid.info.origin = m.pose(float(lo[0]), float(lo[1]), 0.0, TYPES)
        grid.data = np.where(inside, 100, 0).astype(np.int8).ravel().tolist()
        return grid

    def _goal_status_since(self, t: float) -> int | None:
        """The status of the newest goal accepted at or after ``t``, if any."""
        newer = [v for v in self._goals.values() if v[1] >= t - 1e-6]
        return max(newer, key=lambda v: v[1])[0] if newer else None

    def publish_step(self, record: StepRecord, monitors: list[str]) -> None:
        """Publish the step's diagnostics and the decision (the sink's work)."""
        statuses = m.step_statuses(record, monitors)
        if self._running is not None and self._running.action == "SH":
            statuses.append(_help_status(record.t_end))
        self.diagnostics.publish(m.diagnostics(record.t_end, statuses, TYPES))
        self.decision.publish(m.string(json.dumps({
            "t": record.t_end, "step": record.index, "action": record.next_action,
            "reason": record.reason, "observation": record.observation,
            "top_states": [[n, round(p, 6)] for n, p in record.top_states],
            "marginals": {k: round(p, 6) for k, p in record.marginals.items()},
        }), TYPES))


def _help_status(t: float) -> m.Status:
    return (m.ERROR, "vigia/help", "vigia asks for help: call the help_done Trigger service when "
            "done", {"since": round(t, 3)})


# -- the actions: a start and a poll each (the poll gets the seconds since the start) ----------

def _start_np(a: RosAdapter, run: _Running) -> None:
    spec = a.config.actions
    pose = a._pose or (0.0, 0.0, 0.0)
    centre = point_ahead(a._plan, pose, spec.block_ahead + spec.block_radius)
    a._blocked.append(centre)
    a._blocked_pub.publish(a._mask())
    run.data.update(centre=centre, phase="settle")
    a._hold()


def _poll_np(a: RosAdapter, run: _Running, elapsed: float) -> ActionOutcome | None:
    spec = a.config.actions
    cx, cy = run.data["centre"]
    where = f"({cx:.1f}, {cy:.1f})"
    a._hold()
    if run.data["phase"] == "settle":
        if elapsed < spec.block_settle:
            return None
        run.data.update(phase="plan", sent=a.clock.now(), plans=a._plan_count)
        if not a._send_goal():
            return ActionOutcome(note=f"no goal to plan to around {where}")
        return None
    status = a._goal_status_since(run.data["sent"])
    plan = a._plan
    if a._plan_count > run.data["plans"] and plan is not None:
        clear = float(np.hypot(plan[:, 0] - cx, plan[:, 1] - cy).min())
        if clear >= 0.9 * spec.block_radius:
            length = distance_along(plan, *(a._pose or (0.0, 0.0))[:2])
            return ActionOutcome(frozenset({"ALT"}), f"new route of {length:.1f} m around "
                                 f"{where}")
    if status == 6:
        return ActionOutcome(note=f"no route around {where}: Nav2 aborted the goal")
    if a.clock.now() - run.data["sent"] > a.config.timeouts.plan:
        return ActionOutcome(note=f"no new plan around {where} in "
                             f"{a.config.timeouts.plan:g} s")
    return None


def _start_rl(a: RosAdapter, run: _Running) -> None:
    a._hold()
    run.data["poses"] = a._pose_count
    if a.config.actions.relocalize == "initial_pose":
        sxy, sth = a.config.actions.initial_pose_spread
        msg = ros_type("geometry_msgs/msg/PoseWithCovarianceStamped")()
        msg.header = m.header(a.clock.now(), a.config.frame, TYPES)
        msg.pose.pose = m.pose(*(a._pose or (0.0, 0.0, 0.0)), TYPES)
        cov = np.zeros(36)
        cov[0] = cov[7] = sxy**2
        cov[35] = sth**2
        msg.pose.covariance = cov
        a._initial_pose.publish(msg)
        run.data["how"] = "an initial pose"
    elif a._reinitialize.service_is_ready():
        run.future = a._reinitialize.call_async(ros_type("std_srvs/srv/Empty").Request())
        run.data["how"] = "global reinitialization"
    else:
        run.data["how"] = None


def _poll_rl(a: RosAdapter, run: _Running, elapsed: float) -> ActionOutcome | None:
    a._hold()
    name = a.config.services.reinitialize
    if run.data["how"] is None:
        return ActionOutcome(note=f"no relocalization: the service {name} is not there")
    if run.future is not None and not run.future.done():
        if elapsed > a.config.timeouts.service:
            return ActionOutcome(note=f"{name} did not answer in {a.config.timeouts.service:g} s")
        return None
    if a._pose_count > run.data["poses"]:
        return ActionOutcome(note=f"relocalized by {run.data['how']} in {elapsed:.1f} s")
    if elapsed > a.config.timeouts.service:
        return ActionOutcome(note=f"no new pose estimate on {a.config.topics.pose} after "
                             f"{run.data['how']} in {a.config.timeouts.service:g} s")
    return None


def _start_ma(a: RosAdapter, run: _Running) -> None:
    run.data.update(origin=a._odom, heading=None)


def _poll_ma(a: RosAdapter, run: _Running, elapsed: float) -> ActionOutcome | None:
    spec, odom = a.config.actions, a._odom
    if odom is None or run.data["origin"] is None:
        return ActionOutcome(note="no odometry to move away by")
    ox, oy, _ = run.data["origin"]
    backed = math.hypot(odom[0] - ox, odom[1] - oy)
    if run.data["heading"] is None:
        room = a._clearance(forward=False)
        if backed < spec.back_off and elapsed < 2 * spec.back_off / spec.back_off_speed \
                and room > spec.stop_distance:
            a._publish_drive(-spec.back_off_speed, 0.0)
            return None
        side = a._freer_side()
        run.data.update(heading=odom[2] + side * spec.turn_away, side=side)
    error = wrap_angle(run.data["heading"] - odom[2])
    if abs(error) < 0.05 or elapsed > spec.move_away_time:
        side = "left" if run.data["side"] > 0 else "right"
        return ActionOutcome(note=f"backed off {backed:.2f} m and turned {side}")
    a._publish_drive(0.0, float(np.clip(2.0 * error, -1.2, 1.2)))
    return None


def _start_go(a: RosAdapter, run: _Running) -> None:
    pose = a._pose
    run.data["to_go"] = (None if a._plan is None or pose is None
                         else distance_along(a._plan, pose[0], pose[1]))


def _poll_go(a: RosAdapter, run: _Running, elapsed: float) -> ActionOutcome | None:
    spec, plan, pose = a.config.actions, a._plan, a._pose
    if plan is None or pose is None or run.data["to_go"] is None:
        return ActionOutcome(note="no path to go along")
    gained = run.data["to_go"] - distance_along(plan, pose[0], pose[1])
    if gained >= spec.go_pass:
        return ActionOutcome(frozenset({"BO"}), f"through the opening: {gained:.2f} m further "
                             "along the path")
    if elapsed >= spec.go_time:
        return ActionOutcome(note=f"no way through: {gained:.2f} m gained in {spec.go_time:g} s")
    tx, ty = point_ahead(plan, pose, spec.go_lookahead)
    error = wrap_angle(math.atan2(ty - pose[1], tx - pose[0]) - pose[2])
    free = a._clearance(forward=True) > spec.stop_distance
    v = spec.go_speed * max(0.0, math.cos(error)) if free else 0.0
    a._publish_drive(v, float(np.clip(2.0 * error, -1.2, 1.2)))
    return None


def _start_sh(a: RosAdapter, run: _Running) -> None:
    a._help_done = False
    a._hold()
    a.diagnostics.publish(m.diagnostics(a.clock.now(), [_help_status(a.clock.now())], TYPES))


def _poll_sh(a: RosAdapter, run: _Running, elapsed: float) -> ActionOutcome | None:
    if a._help_done:
        return ActionOutcome(note=f"help came after {elapsed:.1f} s")
    now = a.clock.now()
    if now - run.data.get("asked", -math.inf) >= 1.0:  # the request, once a second
        a.diagnostics.publish(m.diagnostics(now, [_help_status(run.t0)], TYPES))
        run.data["asked"] = now
    a._hold()
    return None


def _start_gu(a: RosAdapter, run: _Running) -> None:
    request = ros_type("action_msgs/srv/CancelGoal").Request()
    current = a._current_goal()
    if current is not None:  # else every goal (a zero id and stamp cancels all)
        request.goal_info.goal_id.uuid = np.frombuffer(current[0], dtype=np.uint8)
    a._blocked.clear()
    if a._cancel.service_is_ready():
        run.future = a._cancel.call_async(request)


def _poll_gu(a: RosAdapter, run: _Running, elapsed: float) -> ActionOutcome | None:
    name = a.config.services.cancel
    if run.future is None:
        return ActionOutcome(note=f"could not give up: the service {name} is not there")
    if not run.future.done():
        if elapsed > a.config.timeouts.service:
            return ActionOutcome(note=f"{name} did not answer in {a.config.timeouts.service:g} s")
        return None
    response = run.future.result()
    codes = {0: "cancelled", 1: "cancel rejected", 2: "unknown goal", 3: "goal already ended"}
    return ActionOutcome(note=f"gave up the goal: {codes.get(response.return_code, 'error')}"
                         f" ({len(response.goals_canceling)} goal(s) cancelling)")


_STARTS: dict[str, Callable[[RosAdapter, _Running], None]] = {
    "NP": _start_np, "RL": _start_rl, "GO": _start_go, "MA": _start_ma, "SH": _start_sh,
    "GU": _start_gu}
_POLLS: dict[str, Callable[[RosAdapter, _Running, float], ActionOutcome | None]] = {
    "NP": _poll_np, "RL": _poll_rl, "GO": _poll_go, "MA": _poll_ma, "SH": _poll_sh,
    "GU": _poll_gu}


class DecisionPublisher:
    """A supervisor sink: ``/diagnostics`` and ``/vigia/decision`` at the start and after every
    step, through ``adapter``'s publishers."""

    def __init__(self, adapter: RosAdapter) -> None:
        self.adapter = adapter
        self._monitors: list[str] = []

    def begin(self, header: dict[str, object]) -> None:
        self._monitors = [str(mon["name"]) for mon in header["monitors"]]  # type: ignore[index, union-attr, attr-defined]
        self.adapter.decision.publish(m.string(json.dumps({
            "t": header["t_start"], "step": -1, "action": header["first_action"],
            "reason": header["reason"], "observation": None,
            "top_states": header["top_states"], "marginals": header["marginals"]}), TYPES))

    def step(self, record: StepRecord) -> None:
        self.adapter.publish_step(record, self._monitors)

    def end(self, summary: dict[str, object]) -> None:
        pass


def supervise_live(*, ros_args: list[str], config_path: str | None = None,
                   model: str | None = None, decisor: str | None = None,
                   duration: float | None = None, trace: str | None = None,
                   figure: str | None = None, printer: Any = None) -> dict[str, object]:
    """``vigia supervise --ros``: start the node, wait for the robot, supervise it until every
    task has ended (a robot that reports its tasks), ``duration`` robot seconds or Ctrl-C; the
    run's summary (the keys of ``vigia run --json``); ``figure``: a PNG of the run as
    ``vigia replay`` draws it."""

    table, source = read_config(config_path)
    config = RosConfig.from_table(table, source)
    pomdp = load_model(model)
    chosen = solved_decisor(decisor, pomdp) if decisor else None
    supervision = SupervisorConfig.from_table(table, source)
    # a config for the node's [ros] names alone keeps vigia's monitors (not none)
    monitors = build_monitors(table, source) if "monitors" in table else load_monitors()
    path = Path(trace or f"runs/live-{time.strftime('%Y%m%d-%H%M%S')}.jsonl")
    context, node = start(ros_args, name=config.node)
    try:
        clock = RosClock(node, config)
        adapter = RosAdapter(node, clock, config)
        sinks: list[Any] = [DecisionPublisher(adapter)]
        if printer is not None:
            sinks.append(printer)
        supervisor = Supervisor(pomdp, adapter, clock=clock, config=supervision,
                                monitors=monitors, decisor=chosen, sinks=sinks)
        supervisor.warm_up()  # before the robot waits on us: compiling is no silence of its
        adapter.wait_for_robot()
        supervisor.sinks.insert(0, JsonlTrace(path))  # the file once there is a robot
        try:
            result = supervisor.run(duration=duration)
            reason, message, steps = result.reason, result.message, result.actions
            elapsed = result.duration
            if figure is not None:
                from vigia.plots.replay import plot_replay

                plot_replay(result, figure, f"vigia supervise --ros: {len(steps)} steps, "
                            f"{' '.join(recoveries(steps)) or 'no recovery'}")
        except KeyboardInterrupt:
            records = read_trace(path)
            steps = [str(r["action"]) for r in records if r["kind"] == "step"]
            reason, message = StopReason.INTERRUPTED, "interrupted"
            elapsed = clock.now() - float(records[0]["t_start"])  # type: ignore[arg-type]
        report = adapter.tasks or {}
        endings = adapter.goal_endings()
        summary: dict[str, object] = {
            "scenario": report.get("scenario"), "seed": report.get("seed"),
            "reached_goal": bool(report.get("reached_goal", bool(endings) and all(
                e == "succeeded" for e in endings))),
            "ending": report.get("ending", endings[-1] if endings else "none"),
            "duration": round(elapsed, 3), "actions": steps, "recoveries": recoveries(steps),
            "tasks": report.get("tasks", [{"ended": e} for e in endings]),
            "stop_reason": reason.value, "message": message,
            "error": type(adapter.failure).__name__ if adapter.failure else None,
            "trace": str(path), **({"figure": figure} if figure else {})}
        return summary
    finally:
        shutdown(context, node)

