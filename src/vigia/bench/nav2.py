"""A Nav2-style navigator on the same bench: the baseline vigia's supervisor is measured against.

As Nav2 with its default behaviors: follow the path until Nav2's ``SimpleProgressChecker``
(0.5 m in 10 s; vigia's EPS monitor with Nav2's defaults) fails; then replan on a costmap with an
obstacle layer (what the lidar sees now, inflated, kept until cleared); at each further failure
first the next recovery of a round robin (spin 1.57 rad, wait 5 s, back up 0.30 m at 0.05 m/s,
clear the costmaps) and then a replan; after 6 retries, abort the task and take the next. Its
recoveries are chosen blindly, whatever the cause: that is the comparison.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from vigia.bench.behaviors import Behavior, Command
from vigia.bench.scenario import Scenario
from vigia.bench.world import BenchWorld
from vigia.monitors.eps import ProgressMonitor
from vigia.monitors.geometry import wrap_angle


@dataclass(frozen=True)
class Nav2Spec:
    """Nav2's defaults (nav2_params.yaml and the default behavior tree)."""

    retries: int = 6
    spin: float = 1.57
    spin_speed: float = 1.0
    wait: float = 5.0
    backup_distance: float = 0.30
    backup_speed: float = 0.05


class ClearCostmaps(Behavior):
    action = "clear"

    def command(self) -> Command:
        self.world.nav.planner.clear_marks()
        return self.finish("costmaps cleared")


class Spin(Behavior):
    action = "spin"

    def __init__(self, world: BenchWorld) -> None:
        super().__init__(world)
        self.turned, self.last = 0.0, world.nav.pose[2]

    def command(self) -> Command:
        heading = self.world.nav.pose[2]
        self.turned += abs(wrap_angle(heading - self.last))
        self.last = heading
        if self.turned >= NAV2.spin or self.elapsed > 10.0:
            return self.finish(f"spun {self.turned:.2f} rad")
        return 0.0, NAV2.spin_speed


class Wait(Behavior):
    action = "wait"

    def command(self) -> Command:
        return self.finish("waited") if self.elapsed >= NAV2.wait else (0.0, 0.0)


class BackUp(Behavior):
    action = "backup"

    def __init__(self, world: BenchWorld) -> None:
        super().__init__(world)
        self.origin = world.nav.pose[:2].copy()

    def command(self) -> Command:
        backed = math.hypot(*(self.world.nav.pose[:2] - self.origin))
        if backed >= NAV2.backup_distance or self.elapsed > 15.0:
            return self.finish(f"backed up {backed:.2f} m")
        return -NAV2.backup_speed, 0.0


NAV2 = Nav2Spec()
ROUND_ROBIN: tuple[type[Behavior], ...] = (Spin, Wait, BackUp, ClearCostmaps)


@dataclass(frozen=True, eq=False)
class Nav2Run:
    scenario: Scenario
    seed: int | None
    world: BenchWorld
    recoveries: list[str] = field(default_factory=list)

    @property
    def reached_goal(self) -> bool:
        return self.world.reached_all

    @property
    def ending(self) -> str:
        return "aborted" if self.world.ending == "GU" else self.world.ending

    @property
    def duration(self) -> float:
        return self.world.time


def run_nav2(scenario: Scenario, *, seed: int | None = 0) -> Nav2Run:
    """Run ``scenario`` under the Nav2-style navigator, to the end or the time limit."""
    world = BenchWorld(scenario, np.random.default_rng(seed))
    run = Nav2Run(scenario, seed, world)
    checker = ProgressMonitor()
    task, retries = world.nav.index, 0
    world.start("FP")
    while not world.finished:
        world.step()
        samples = world.take_samples()
        if world.nav.index != task:  # a new task: fresh retries and progress checker
            task, retries = world.nav.index, 0
            checker.reset()
        behavior = world.behavior
        assert behavior is not None
        if behavior.action != "FP":
            if behavior.outcome is not None:
                _replan(world)
                checker.reset()
                world.start("FP")
            continue
        if not any(checker.check(s) is not None for s in samples):
            continue
        checker.reset()
        if retries >= NAV2.retries:
            world.end_task("abandoned")
            run.recoveries.append("abort")
            task, retries = world.nav.index, 0
            continue
        retries += 1
        if retries == 1:
            run.recoveries.append("replan")
            _replan(world)
            continue
        recovery = ROUND_ROBIN[(retries - 2) % len(ROUND_ROBIN)]
        run.recoveries.append(recovery.action)
        world.behavior = recovery(world)
    return run


def _replan(world: BenchWorld) -> None:
    """Mark what the lidar sees now (a little behind each hit, inflated by the robot radius)
    into the costmap and plan again; the old plan stays when there is no new one."""
    world.mark_seen(world.robot_spec.lidar_range)
    world.nav.try_replan()
