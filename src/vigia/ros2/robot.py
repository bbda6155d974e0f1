"""The bench's simulated robot as a ROS 2 robot running a Nav2 stand-in (``vigia bench serve``).

It runs a :class:`~vigia.bench.BenchWorld` (the same world, stack and faults as ``vigia run``)
one simulation step at a time, in real time or ``rate`` times faster, and publishes its clock on
``/clock``. Towards the supervisor it behaves as a robot with Nav2 does:

- it is also the mission: each task's goal goes out on ``/goal_pose``, and a goal that comes in
  there starts a NavigateToPose goal (a plan from where the robot is, status on
  ``/navigate_to_pose/_action/status``); ``cancel_goal`` abandons the task, the next one follows;
- it publishes ``/odom`` (its pose estimate and measured speeds: its odometry frame is the map),
  ``/amcl_pose`` (as AMCL does: after 0.25 m or 0.2 rad of motion, and after a
  relocalization), ``/plan`` when it changes, ``/scan``, ``/cmd_vel`` while its controller drives,
  and its task list on ``/vigia/tasks``;
- velocity commands on ``/cmd_vel`` from any other node take the base while they keep coming (a
  command older than ``timeouts.command`` is stale), as a twist mux gives them priority;
- ``/reinitialize_global_localization`` and ``/initialpose`` relocalize it after the bench's
  relocalization time; a keepout mask on the blocked topic is marked in its planner;
- it plays the operator too: a vigia help request on ``/diagnostics`` is answered after the
  bench's help delay (hardware repaired, the robot relocalized) by calling vigia's Trigger.
"""

from __future__ import annotations

import json
import math
import time
import uuid
from dataclasses import dataclass
from typing import Any

import numpy as np

from vigia.bench.behaviors import Behavior, Command
from vigia.bench.scenario import Scenario
from vigia.bench.world import BenchWorld
from vigia.ros import messages as m
from vigia.ros2.config import QoS, RosConfig
from vigia.ros2.env import TYPES, ros_type
from vigia.ros2.node import qos_profile
from vigia.supervisor.telemetry import Telemetry

#: AMCL's defaults: a new estimate after this much motion (update_min_d, update_min_a).
AMCL_UPDATE = (0.25, 0.2)
SUCCEEDED, CANCELED, ABORTED, EXECUTING = 4, 5, 6, 2
#: A goal this near the current task's goal is that task's (sent again, or read off the plan).
GOAL_MATCH = 0.5
#: Nav2's default behavior tree plans anew (and publishes the plan) once a second.
PLAN_PERIOD = 1.0
#: AMCL's pose publisher: reliable, transient local, depth 1.
AMCL_QOS = QoS("reliable", "transient_local", 1)
#: In lockstep, wall seconds a step waits for the supervisor's heartbeat (a loaded machine may
#: hold a process that long); three such silences in a row and the supervisor is gone.
LOCKSTEP_TIMEOUT = 30.0
#: Wall seconds of one wait for the heartbeat: always the same, so that rclpy's executor keeps its
#: wait set and runs every ready callback of one wait (see vigia.ros2.node).
POLL = 0.05
#: In lockstep, the clock goes out again this often (wall s) while the robot waits.
RESEND = 0.25


class BaseCommand(Behavior):
    """The base driven by someone else's velocity commands (the supervisor's recoveries)."""

    action = "cmd_vel"

    def __init__(self, world: BenchWorld, robot: BenchRobot) -> None:
        super().__init__(world)
        self.robot = robot

    def command(self) -> Command:
        return self.robot.external[:2]


@dataclass
class _Goal:
    uid: bytes
    accepted: float
    status: int = EXECUTING


class BenchRobot:
    """``scenario`` with ``seed`` behind the ROS 2 interfaces of a Nav2 robot, on ``node``."""

    def __init__(self, scenario: Scenario, seed: int | None, node: Any, config: RosConfig,
                 *, rate: float = 1.0, lockstep: bool = False,
                 lockstep_timeout: float = LOCKSTEP_TIMEOUT) -> None:
        from rclpy.executors import SingleThreadedExecutor

        self.scenario, self.seed, self.node, self.config, self.rate = (
            scenario, seed, node, config, rate)
        self.lockstep, self.lockstep_timeout = lockstep, lockstep_timeout
        self._waited_for = -math.inf  # the supervisor's last heartbeat
        self._missed = 0
        self._callbacks = 0  # callbacks run
        self.world = BenchWorld(scenario, np.random.default_rng(seed))
        self.executor = SingleThreadedExecutor(context=node.context)
        self.executor.add_node(node)
        topics, qos, msg = config.topics, config.qos, ros_type
        pub = node.create_publisher
        self._clock = pub(msg("rosgraph_msgs/msg/Clock"), topics.clock, 10)
        self._odom = pub(msg("nav_msgs/msg/Odometry"), topics.odom, 10)
        self._amcl = pub(msg("geometry_msgs/msg/PoseWithCovarianceStamped"), topics.pose,
                         qos_profile(AMCL_QOS))
        self._cmd = pub(msg("geometry_msgs/msg/Twist"), topics.cmd_vel, 10)
        self._plan = pub(msg("nav_msgs/msg/Path"), topics.plan, 10)
        self._goal_pub = pub(msg("geometry_msgs/msg/PoseStamped"), topics.goal, 10)
        self._scan = pub(msg("sensor_msgs/msg/LaserScan"), topics.scan, 10)
        self._status = pub(msg("action_msgs/msg/GoalStatusArray"), topics.status,
                           qos_profile(qos["status"]))
        self._tasks = pub(msg("std_msgs/msg/String"), topics.tasks, qos_profile(qos["tasks"]))
        sub = node.create_subscription
        sub(msg("geometry_msgs/msg/PoseStamped"), topics.goal, self._on_goal, 10)
        sub(msg("geometry_msgs/msg/Twist"), topics.drive, self._on_drive, 10)
        sub(msg("nav_msgs/msg/OccupancyGrid"), topics.blocked, self._on_blocked,
            qos_profile(qos["blocked"]))
        sub(msg("geometry_msgs/msg/PoseWithCovarianceStamped"), topics.initial_pose,
            self._on_initial_pose, 10)
        sub(msg("diagnostic_msgs/msg/DiagnosticArray"), topics.diagnostics,
            self._on_diagnostics, 10)
        sub(msg("std_msgs/msg/String"), topics.decision, self._on_decision, 10)
        sub(msg("rosgraph_msgs/msg/Clock"), topics.heartbeat, self._on_heartbeat,
            qos_profile(qos["heartbeat"]))
        services = config.services
        node.create_service(msg("std_srvs/srv/Empty"), services.reinitialize,
                            self._on_reinitialize)
        node.create_service(msg("action_msgs/srv/CancelGoal"), services.cancel, self._on_cancel)
        self._help_done = node.create_client(msg("std_srvs/srv/Trigger"), services.help_done)
        self._own_gid: bytes | None = None
        #: The latest command from another node: ``(v, w, time)``.
        self.external: tuple[float, float, float] = (0.0, 0.0, -math.inf)
        self._goals: list[_Goal] = []
        self._replan = False  # the costmap changed since the last plan
        self._task = -1  # the task whose goal was last sent
        self._sent_plan: np.ndarray | None = None
        self._plan_at = -math.inf
        self._amcl_at: np.ndarray | None = None
        self._relocalize_at: tuple[float, Any] | None = None  # (time, pose or None)
        self._help_at: float | None = None
        self._help_future: Any = None
        self.supervised = False  # a decision of the supervisor came

    # -- callbacks --------------------------------------------------------------------------

    @property
    def now(self) -> float:
        return self.world.time

    def _on_goal(self, msg: Any) -> None:
        self._callbacks += 1
        goal = self.world.nav.goal
        if goal is None or math.hypot(msg.pose.position.x - goal[0],
                                      msg.pose.position.y - goal[1]) > GOAL_MATCH:
            return  # not this robot's task: a goal elsewhere is the mission's to send
        for g in self._goals:
            if g.status == EXECUTING:
                g.status = CANCELED  # preempted by the new goal, as bt_navigator does
        current = _Goal(uuid.uuid4().bytes, self.now)
        self._goals = [*self._goals[-9:], current]
        self.external = (0.0, 0.0, -math.inf)  # a new goal: Nav2 has the base again
        nav = self.world.nav
        if self._replan or nav.path is None:  # the stack replans at 1 Hz by itself
            self._replan = False
            if not nav.try_replan(self.now):
                current.status = ABORTED
                self.world.stop()
                self._publish_status()
                return
        self.world.start("FP")
        self._publish_status()

    def _on_drive(self, msg: Any, info: Any) -> None:
        self._callbacks += 1
        if self._own_gid is None:
            self._own_gid = next((bytes(e.endpoint_gid) for e in
                                  self.node.get_publishers_info_by_topic(self.config.topics.drive)
                                  if e.node_name == self.node.get_name()), b"")
        if bytes(info["publisher_gid"]["data"]) != self._own_gid:
            self.external = (msg.linear.x, msg.angular.z, self.now)

    def _on_blocked(self, msg: Any) -> None:
        self._callbacks += 1
        info = msg.info
        cells = np.asarray(msg.data, dtype=np.int16).reshape(info.height, info.width)
        rows, cols = np.nonzero(cells >= 50)
        if len(rows):
            ox, oy = info.origin.position.x, info.origin.position.y
            points = np.column_stack([ox + (cols + 0.5) * info.resolution,
                                      oy + (rows + 0.5) * info.resolution])
            costmap = self.world.nav.costmap
            mask = np.zeros(costmap.shape, dtype=bool)
            mask[costmap.cells(points)] = True
            costmap.mark(mask)
            self._replan = True

    def _on_initial_pose(self, msg: Any) -> None:
        self._callbacks += 1
        self._relocalize_at = (self.now + self.scenario.behaviors.relocalize_time,
                               (m.planar(msg.pose.pose), msg.pose.covariance))

    def _on_reinitialize(self, request: Any, response: Any) -> Any:
        self._relocalize_at = (self.now + self.scenario.behaviors.relocalize_time, None)
        return response

    def _on_cancel(self, request: Any, response: Any) -> Any:
        wanted = bytes(request.goal_info.goal_id.uuid)
        every = not any(wanted)
        hit = [g for g in self._goals if g.status == EXECUTING and (every or g.uid == wanted)]
        if not hit:
            response.return_code = 2 if not every else 3
            return response
        for g in hit:
            g.status = CANCELED
            info = ros_type("action_msgs/msg/GoalInfo")()
            info.goal_id.uuid = np.frombuffer(g.uid, dtype=np.uint8)
            info.stamp = m.stamp(g.accepted, TYPES)
            response.goals_canceling.append(info)
        self.world.stop()
        if not self.world.nav.done:
            self.world.end_task("abandoned")  # the mission gives the task up
        self._publish_status()
        return response

    def _on_diagnostics(self, msg: Any) -> None:
        self._callbacks += 1
        asks = any(s.name == "vigia/help" and s.level == m.ERROR for s in msg.status)
        if asks and self._help_at is None:
            self._help_at = self.now + self.scenario.behaviors.help_delay

    def _on_decision(self, msg: Any) -> None:
        self._callbacks += 1
        self.supervised = True

    def _on_heartbeat(self, msg: Any) -> None:
        self._callbacks += 1
        self._waited_for = max(self._waited_for, m.seconds(msg.clock))

    def _keep_step(self, t: float, until: float | None = None) -> None:
        """In lockstep, wait until the supervisor waits for the step after time ``t``; a
        supervisor silent for ``lockstep_timeout`` wall seconds three times in a row is gone, and
        the robot runs on by itself. ``until``: a wall deadline (monotonic) of its own, no miss
        counted when it comes first."""
        if not self.lockstep:
            return
        due = t + self.scenario.step_time - 1e-6
        limit = time.monotonic() + self.lockstep_timeout
        end = limit if until is None else min(limit, until)
        sent = time.monotonic()
        while self._waited_for < due:
            left = end - time.monotonic()
            if left <= 0:
                if end == limit:  # the supervisor's silence, not the caller's deadline
                    self._missed += 1
                    self.lockstep = self._missed < 3  # three long silences: it is gone
                return
            if time.monotonic() - sent >= RESEND:  # the clock is best effort: say it again
                self._clock.publish(ros_type("rosgraph_msgs/msg/Clock")(clock=m.stamp(t, TYPES)))
                sent = time.monotonic()
            self.executor.spin_once(timeout_sec=POLL)
        self._missed = 0
        for _ in range(20):  # the tick's commands, sent before its heartbeat
            before = self._callbacks
            self.executor.spin_once(timeout_sec=0.0)
            if self._callbacks == before:
                break

    # -- the loop ---------------------------------------------------------------------------

    def _driven(self) -> bool:
        return self.now - self.external[2] <= self.config.timeouts.command

    def _choose_behavior(self) -> None:
        world = self.world
        navigating = any(g.status == EXECUTING for g in self._goals[-1:])
        if self._driven():
            if not isinstance(world.behavior, BaseCommand):
                world.behavior = BaseCommand(world, self)
        elif navigating:
            if world.behavior is None or world.behavior.action != "FP":
                world.start("FP")
        else:
            world.stop()

    def _events(self) -> None:
        world = self.world
        if self._relocalize_at is not None and self.now >= self._relocalize_at[0] - 1e-9:
            _, given = self._relocalize_at
            self._relocalize_at = None
            if given is None or _within(given, world.sim.pose):
                world.relocalize()
            else:  # AMCL converges where it was told
                world.nav.localizer.displace(np.array(given[0]) - world.nav.pose)
            self._publish_amcl(force=True)
        if self._help_at is not None and self.now >= self._help_at - 1e-9:
            self._help_at = None
            world.repair()
            world.relocalize()  # the operator sets the pose; the stack plans anew
            self._publish_amcl(force=True)
            if self._help_done.service_is_ready():
                self._help_future = self._help_done.call_async(
                    ros_type("std_srvs/srv/Trigger").Request())

    def _tasks_changed(self) -> None:
        nav = self.world.nav
        if nav.index == self._task:
            return
        if self._goals and self._goals[-1].status == EXECUTING and nav.results:
            ended = nav.results[-1].ended
            self._goals[-1].status = CANCELED if ended == "abandoned" else SUCCEEDED
            self._publish_status()
        self._task = nav.index
        self._publish_tasks()
        goal = nav.goal
        if goal is not None:
            self._goal_pub.publish(m.goal(self.now, goal, self.config.frame, TYPES))

    def step(self) -> None:
        """One simulation step and what the robot publishes after it."""
        self._choose_behavior()
        self._events()
        drove = self.world.behavior is not None and self.world.behavior.action == "FP"
        self.world.step()
        for sample in self.world.take_samples():
            self._publish_sample(sample, drove)
        self._tasks_changed()

    def _publish_sample(self, s: Telemetry, drove: bool) -> None:
        """One sample's messages: its command and plan, then the odometry that makes it, the
        estimate, the scan, and last the clock."""
        types, frame = TYPES, self.config.frame
        if drove:
            self._cmd.publish(m.command(s, types))
        if s.path is not None and (self._sent_plan is None or s.t - self._plan_at >= PLAN_PERIOD
                                   or not np.array_equal(s.path, self._sent_plan)):
            self._sent_plan, self._plan_at = s.path, s.t
            self._plan.publish(m.plan(s.t, s.path, frame, types))
        self._odom.publish(m.odometry(s, frame, types))
        self._publish_amcl()
        self._publish_scan(s.t)
        self._clock.publish(ros_type("rosgraph_msgs/msg/Clock")(clock=m.stamp(s.t, types)))

    def _publish_amcl(self, force: bool = False) -> None:
        est = self.world.nav.pose
        last = self._amcl_at
        if not force and last is not None and math.hypot(*(est[:2] - last[:2])) < AMCL_UPDATE[0] \
                and abs(math.remainder(est[2] - last[2], 2 * math.pi)) < AMCL_UPDATE[1]:
            return
        self._amcl_at = est.copy()
        msg = ros_type("geometry_msgs/msg/PoseWithCovarianceStamped")()
        msg.header = m.header(self.now, self.config.frame, TYPES)
        msg.pose.pose = m.pose(float(est[0]), float(est[1]), float(est[2]), TYPES)
        self._amcl.publish(msg)

    def _publish_scan(self, t: float) -> None:
        lidar, spec = self.world.sim.lidar, self.world.robot_spec
        msg = ros_type("sensor_msgs/msg/LaserScan")()
        msg.header = m.header(t, "base_link", TYPES)
        n = int(spec.lidar_beams)
        msg.angle_min, msg.angle_max = float(lidar.angle_min), float(lidar.angle_max)
        msg.angle_increment = float(lidar.angle_inc)
        msg.range_min, msg.range_max = 0.0, float(spec.lidar_range)
        ranges = np.full(n, math.inf)
        points = self.world.points
        if len(points):
            beam = np.rint((np.arctan2(points[:, 1], points[:, 0]) - lidar.angle_min)
                           / lidar.angle_inc).astype(int)
            ok = (beam >= 0) & (beam < n)
            ranges[beam[ok]] = np.hypot(points[ok, 0], points[ok, 1])
        msg.ranges = ranges.astype(np.float32).tolist()
        self._scan.publish(msg)

    def _publish_status(self) -> None:
        array = ros_type("action_msgs/msg/GoalStatusArray")()
        for g in self._goals:
            status = ros_type("action_msgs/msg/GoalStatus")()
            status.goal_info.goal_id.uuid = np.frombuffer(g.uid, dtype=np.uint8)
            status.goal_info.stamp = m.stamp(g.accepted, TYPES)
            status.status = g.status
            array.status_list.append(status)
        self._status.publish(array)

    def report(self) -> dict[str, object]:
        """The task list as ``/vigia/tasks`` carries it."""
        world = self.world
        return {"scenario": self.scenario.name, "seed": self.seed, "done": world.finished,
                "ending": world.ending, "reached_goal": world.reached_all,
                "duration": round(world.time, 3), "goals": list(self.scenario.goals),
                "tasks": [{"place": r.place, "ended": r.ended, "t": round(r.t, 3)}
                          for r in world.nav.results]}

    def _publish_tasks(self) -> None:
        self._tasks.publish(m.string(json.dumps(self.report()), TYPES))

    def _publish_idle(self, t: float | None = None) -> None:
        """Standing (before the supervisor's first decision, after the end): the clock at ``t``
        (default the world's time), the pose and the plan as they are."""
        world = self.world
        est = world.nav.pose
        s = Telemetry(world.time if t is None else t, float(est[0]), float(est[1]),
                      float(est[2]), 0.0, 0.0, 0.0, 0.0, world.nav.published_plan,
                      world.nav.goal)
        self._publish_sample(s, drove=False)

    def serve(self, *, wait: float = 0.0, linger: float = 2.0) -> dict[str, object]:
        """Run to the scenario's end: first up to ``wait`` wall seconds for the supervisor's first
        decision (the clock held at 0), then step at ``rate`` (0: as fast as it can; in lockstep
        never ahead of the supervisor's tick), then keep
        the clock going ``linger`` wall seconds so the supervisor sees the end. The final task
        report."""
        deadline = time.monotonic() + wait
        while not self.supervised and time.monotonic() < deadline:
            self._publish_idle()
            self._spin_for(0.1)
        self._tasks_changed()  # the first goal, once the supervisor listens
        self._spin_for(0.0)
        start_wall, start_sim = time.monotonic(), self.world.time
        while not self.world.finished:
            self._keep_step(self.world.time)
            self.step()
            self._pace(start_wall, start_sim, self.world.time, self.rate)
        self._publish_tasks()
        # A robot whose tasks ended stands and goes on publishing (its odometry and clock) for
        # ``linger`` wall seconds, so the supervisor sees the end: in lockstep still at the
        # supervisor's pace, else at ``rate`` (real time when as fast as it can, so that the
        # clock does not race past the end before the supervisor reads it).
        t, end = self.world.time, time.monotonic() + linger
        start_wall, start_sim = time.monotonic(), t
        while time.monotonic() < end:
            self._keep_step(t, until=end)
            t += self.scenario.step_time
            self._publish_idle(t)
            self._pace(start_wall, start_sim, t, self.rate or 1.0)
        return self.report()

    def _pace(self, start_wall: float, start_sim: float, t: float, rate: float) -> None:
        """Run callbacks until the wall time of sim time ``t`` at ``rate`` (at once when 0)."""
        self.executor.spin_once(timeout_sec=0.0)
        if rate <= 0:
            return
        target = start_wall + (t - start_sim) / rate
        while (left := target - time.monotonic()) > 0:
            self.executor.spin_once(timeout_sec=left)

    def _spin_for(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            self.executor.spin_once(timeout_sec=left)


def _within(given: tuple[tuple[float, float, float], Any], truth: np.ndarray) -> bool:
    """Whether ``truth`` lies within 3 standard deviations of an initial pose and covariance."""
    (x, y, theta), cov = given
    sxy, sth = math.sqrt(max(cov[0], 1e-12)), math.sqrt(max(cov[35], 1e-12))
    return (math.hypot(truth[0] - x, truth[1] - y) <= 3 * sxy
            and abs(math.remainder(truth[2] - theta, 2 * math.pi)) <= 3 * sth)
