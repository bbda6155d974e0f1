"""The robot's navigation software on the bench: tasks, plan, localization, controller.

It knows only what a real stack knows: the floor map, its pose *estimate*, the lidar scan. It never
reads the true pose; the bench's scoring does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vigia.bench.controller import PathFollower
from vigia.bench.localization import Localizer
from vigia.bench.planner import GridPlanner
from vigia.monitors.geometry import distance_along


@dataclass(frozen=True)
class GoalResult:
    """How one task ended: ``reached`` (truly at the goal), ``abandoned`` (Give Up), or
    ``wrong-place`` (the robot believed it arrived but was elsewhere)."""

    place: str
    ended: str
    t: float


class Navigation:
    """Tasks in order, the plan to the current one, the estimate, the reactive controller."""

    def __init__(self, goals: list[tuple[str, tuple[float, float]]], planner: GridPlanner,
                 follower: PathFollower, localizer: Localizer) -> None:
        self.goals, self.planner = goals, planner
        self.follower, self.localizer = follower, localizer
        self.index = 0
        #: The plan the stack publishes, and the route its controller follows: the same but
        #: after a ``wrong-way`` fault (a stale route, followed the wrong way).
        self.path: np.ndarray | None = None
        self.route: np.ndarray | None = None
        self.results: list[GoalResult] = []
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

    def replan(self) -> bool:
        """Plan from the estimate to the current goal; False (and no plan) when there is none."""
        goal = self.goal
        self.path = None if goal is None else self.planner.plan(tuple(self.pose[:2]), goal)
        self.route = self.path
        self.follower.reset()
        return self.path is not None

    def try_replan(self) -> bool:
        """:meth:`replan`, but the old plan (and route) stays when there is no new one."""
        old = self.path, self.route
        if self.replan():
            return True
        self.path, self.route = old
        return False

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
        goal = self.goal
        return goal is not None and math.hypot(goal[0] - self.pose[0], goal[1] - self.pose[1]) \
            <= self.follower.spec.goal_tolerance

    def end_task(self, ended: str, t: float) -> None:
        """Close the current task as ``ended`` and take the next one (with a fresh map)."""
        self.results.append(GoalResult(self.goals[self.index][0], ended, t))
        self.index += 1
        self.planner.clear_marks()
        self.replan()
