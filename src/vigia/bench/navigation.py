"""The robot's navigation stack on the bench, after Nav2: costmap, planner, controller, checkers.

It knows only what a real stack knows: the floor map, its pose *estimate*, the lidar scan. It never
reads the true pose; the bench's scoring does. Following a path (FP) is Nav2's
``navigate_to_pose_w_replanning_and_recovery.xml`` without its recovery subtree:

- the global costmap (:mod:`vigia.bench.costmap`) folds in the scan at its ``update_frequency``;
- the path is recomputed at 1 Hz while following (``<RateController hz="1.0">`` around
  ``ComputePathToPose``); while no path can be computed the controller has none to follow and
  the robot stands;
- the controller follows the path, with Nav2's progress checker
  (``controller_server.progress_checker``: ``SimpleProgressChecker``,
  ``required_movement_radius: 0.5``, ``movement_time_allowance: 10.0``; it is vigia's EPS
  monitor, :class:`vigia.monitors.eps.ProgressMonitor`, with those defaults) and goal checker
  (``general_goal_checker``: ``SimpleGoalChecker``, ``xy_goal_tolerance: 0.25``; the bench's
  goals have no heading, so ``yaw_goal_tolerance`` does not apply).

Failures are typed (:class:`Failure`) with the error names of Nav2's actions
(``nav2_msgs/action/ComputePathToPose.action``: ``NO_VALID_PATH``, ``START_OCCUPIED``,
``GOAL_OCCUPIED``; ``FollowPath.action``: ``FAILED_TO_MAKE_PROGRESS``). They are what a navigator
that reads Nav2's error codes (the ``nav2`` baseline's tree) reacts to; vigia's supervisor reads
its monitors instead.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from vigia.bench.controller import PathFollower
from vigia.bench.costmap import Costmap, CostmapSpec
from vigia.bench.localization import Localizer
from vigia.core.telemetry import Telemetry
from vigia.monitors.eps import ProgressMonitor
from vigia.monitors.geometry import distance_along

Command = tuple[float, float]
STOP: Command = (0.0, 0.0)
#: The plan published while the planner finds none: no points (see ``published_plan``).
NO_PLAN = np.empty((0, 2))
NO_PLAN.flags.writeable = False


@dataclass(frozen=True)
class StackSpec:
    """The stack's rates and checkers; each default is Nav2's (see the module's docstring)."""

    replan_frequency: float = 1.0
    required_movement_radius: float = 0.5
    movement_time_allowance: float = 10.0
    xy_goal_tolerance: float = 0.25
    costmap: CostmapSpec = field(default_factory=CostmapSpec)


@dataclass(frozen=True)
class GoalResult:
    """How one task ended: ``reached`` (truly at the goal), ``abandoned`` (Give Up), or
    ``wrong-place`` (the robot believed it arrived but was elsewhere)."""

    place: str
    ended: str
    t: float


@dataclass(frozen=True)
class Failure:
    """A typed failure of the stack: which server (``planner``, ``controller``), Nav2's error
    name, when, and what happened."""

    server: str
    code: str
    t: float
    message: str


class Navigation:
    """Tasks in order, the costmap and plan to the current one, the estimate, the controller."""

    def __init__(self, goals: list[tuple[str, tuple[float, float]]], costmap: Costmap,
                 follower: PathFollower, localizer: Localizer, spec: StackSpec) -> None:
        self.goals, self.costmap, self.spec = goals, costmap, spec
        self.follower, self.localizer = follower, localizer
        self.index = 0
        #: The plan the stack publishes, and the route its controller follows: the same but
        #: after a ``wrong-way`` fault (a stale route, followed the wrong way).
        self.path: np.ndarray | None = None
        #: Whether the last ComputePathToPose for a goal found no path.
        self.planner_failed = False
        self.route: np.ndarray | None = None
        self.results: list[GoalResult] = []
        #: Every typed failure of the run, in order; :meth:`take_failures` hands out the new ones.
        self.failures: list[Failure] = []
        self._reported = 0
        self.progress = ProgressMonitor(radius=spec.required_movement_radius,
                                        time_allowance=spec.movement_time_allowance,
                                        goal_tolerance=spec.xy_goal_tolerance)
        self._next_plan = -math.inf
        self._next_update = -math.inf
        #: Distance left along the plan over the last seconds, ``(t, to_go)`` (Go Opening
        #: measures its gain against the best of them).
        self.to_go_history: deque[tuple[float, float]] = deque()
        #: Where the front bumper touched something, ``(t, x, y)`` by the estimate.
        self.contacts: list[tuple[float, float, float]] = []
        #: Looking around for landmarks (radians turned so far), and when it last did.
        self.looking: float | None = None
        self.looked_at = -math.inf

    @property
    def goal(self) -> tuple[float, float] | None:
        return self.goals[self.index][1] if self.index < len(self.goals) else None

    @property
    def done(self) -> bool:
        return self.index >= len(self.goals)

    @property
    def pose(self) -> np.ndarray:
        return self.localizer.estimate

    # -- the costmap ------------------------------------------------------------------------

    def sense(self, t: float, points: np.ndarray) -> None:
        """Fold the scan (hits ``(N, 2)`` in the robot frame) into the global costmap, at the
        costmap's update frequency; placed from the estimate, as the stack believes it is."""
        if t < self._next_update - 1e-9:
            return
        self._next_update = t + 1.0 / self.spec.costmap.update_frequency
        self.costmap.observe(self.pose, self.to_map(points))

    def to_map(self, points: np.ndarray) -> np.ndarray:
        """Points ``(N, 2)`` in the robot frame, in the map frame by the estimate."""
        pose = self.pose
        c, s = math.cos(pose[2]), math.sin(pose[2])
        return np.column_stack((pose[0] + c * points[:, 0] - s * points[:, 1],
                                pose[1] + s * points[:, 0] + c * points[:, 1]))

    # -- the planner ------------------------------------------------------------------------

    def compute_path(self, t: float) -> bool:
        """ComputePathToPose from the estimate to the current goal: the new plan and True, or
        no plan, a typed failure and False."""
        goal = self.goal
        stale = self.route_is_stale()
        path, error = (None, "") if goal is None else self.costmap.plan(tuple(self.pose[:2]),
                                                                         goal)
        self.path = path
        self.planner_failed = goal is not None and path is None
        if not stale:  # a controller on a stale route keeps it until restarted (a fault)
            self.route = path
            self.follower.reset()
        if goal is None:
            return False
        if path is None:
            self._fail("planner", error, t, f"no path from ({self.pose[0]:.1f}, "
                       f"{self.pose[1]:.1f}) to ({goal[0]:.1f}, {goal[1]:.1f})")
            return False
        return True

    @property
    def published_plan(self) -> np.ndarray | None:
        """The plan as the stack publishes it in telemetry: the path, empty (no points) while
        its last ComputePathToPose failed (the robot stands: NO_VALID_PATH and the like), and
        ``None`` before it has planned."""
        return NO_PLAN if self.planner_failed else self.path

    def try_replan(self, t: float) -> bool:
        """:meth:`compute_path`, but the old plan (and route) stays when there is no new one."""
        old = self.path, self.route, self.planner_failed
        if self.compute_path(t):
            return True
        self.path, self.route, self.planner_failed = old
        return False

    # -- the controller ---------------------------------------------------------------------

    def follow(self, t: float, points: np.ndarray) -> Command:
        """One control step of following the plan: recompute it at ``replan_frequency``; with
        no plan, stand."""
        if t >= self._next_plan - 1e-9:
            self._next_plan = t + 1.0 / self.spec.replan_frequency
            self.compute_path(t)
        if self.route is None:
            return STOP
        self.to_go_history.append((t, self.to_go()))
        while self.to_go_history and self.to_go_history[0][0] < t - 30.0:
            self.to_go_history.popleft()
        return self.follower.command(self.pose, self.route, points)

    def check_progress(self, sample: Telemetry) -> None:
        """The controller server's progress check on this step's sample (while following); a
        failure is recorded and the checker starts over, as a new FollowPath would."""
        if self.progress.check(sample) is not None:
            spec = self.spec
            self._fail("controller", "FAILED_TO_MAKE_PROGRESS", sample.t,
                       f"moved less than {spec.required_movement_radius:g} m in "
                       f"{spec.movement_time_allowance:g} s")
            self.progress.reset()

    def bumped(self, t: float, reach: float) -> None:
        """The front bumper touched something ``reach`` m ahead of the robot's centre."""
        pose = self.pose
        self.contacts.append((t, pose[0] + reach * math.cos(pose[2]),
                              pose[1] + reach * math.sin(pose[2])))

    def blockage(self, t: float, where: tuple[float, float], points: np.ndarray,
                 memory: float, near: float) -> tuple[float, float] | None:
        """Where the robot met a blockage near ``where`` (a point just ahead on its path): a
        bumper contact of the last ``memory`` s within ``near`` m of it, else a lidar return
        (``points`` in the robot frame) off the walls within ``near`` m of it; None when it
        met nothing there (then there is nothing to mark)."""
        for when, x, y in reversed(self.contacts):
            if when >= t - memory and math.hypot(x - where[0], y - where[1]) <= near:
                return where
        if len(points):
            hits = self.to_map(points)
            close = np.hypot(*(hits - np.asarray(where)).T) <= near
            if (close & self.costmap.off_walls(hits, 0.15)).any():
                return where
        return None

    def route_is_stale(self) -> bool:
        """Whether the controller follows a route other than the published plan (a fault)."""
        return self.route is not None and self.route is not self.path

    def restart(self) -> None:
        """A new FollowPath: fresh progress checker and controller, on the published plan
        (after a recovery)."""
        self.route = self.path
        self.progress.reset()
        self.follower.reset()
        self._next_plan = -math.inf

    # -- queries ----------------------------------------------------------------------------

    def off_path(self) -> float:
        """How far the estimate is from the plan (infinite without one)."""
        if self.path is None:
            return math.inf
        return float(np.hypot(*(self.path - self.pose[:2]).T).min())

    def to_go(self) -> float:
        """Distance left along the plan (straight to the goal without one)."""
        if self.path is not None:
            return distance_along(self.path, *self.pose[:2])
        goal = self.goal
        return math.inf if goal is None else math.hypot(goal[0] - self.pose[0],
                                                        goal[1] - self.pose[1])

    def arrived(self) -> bool:
        """Nav2's goal checker: the estimate within ``xy_goal_tolerance`` of the goal."""
        goal = self.goal
        return goal is not None and math.hypot(goal[0] - self.pose[0], goal[1] - self.pose[1]) \
            <= self.spec.xy_goal_tolerance

    def take_failures(self) -> list[Failure]:
        """The failures since the last call."""
        new = self.failures[self._reported:]
        self._reported = len(self.failures)
        return new

    def _fail(self, server: str, code: str, t: float, message: str) -> None:
        self.failures.append(Failure(server, code, t, message))

    # -- tasks ------------------------------------------------------------------------------

    def end_task(self, ended: str, t: float) -> None:
        """Close the current task as ``ended`` and take the next one (with a fresh costmap)."""
        self.results.append(GoalResult(self.goals[self.index][0], ended, t))
        self.index += 1
        self.costmap.clear()
        self.to_go_history.clear()
        self.contacts.clear()
        self.restart()
        self.compute_path(t)

