"""One bench run's world: the simulation, the robot's navigation, the scenario's events, the log.

:meth:`BenchWorld.step` is one fixed simulation step: the running behavior's command goes
through the (possibly faulty) motors into IR-SIM, odometry updates the estimate, the lidar is read
and a telemetry sample is taken. Everything random comes from the one Generator it is given.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from vigia.bench.behaviors import BEHAVIORS, Behavior
from vigia.bench.controller import PathFollower, scan_points
from vigia.bench.costmap import Costmap
from vigia.bench.localization import Localizer
from vigia.bench.navigation import STOP, Navigation, StackSpec
from vigia.bench.scenario import ANY_RECOVERY, Fault, Scenario
from vigia.bench.simulation import Simulation
from vigia.core.telemetry import Telemetry
from vigia.errors import UnknownNameError

#: How near the true goal the robot must be for a task to count as reached.
REACHED = 0.5
#: The robot is put down at its start place within this error (m, rad), different per seed.
START_NOISE = (0.1, 0.08)
#: The base's bumper reflex, whatever the navigation commands: on contact while driving forward
#: it holds the robot still for ``BUMPER_HOLD`` s (a safety stop), then backs off at
#: ``BACK_OFF_SPEED`` for ``BACK_OFF_TIME`` s and hands control back.
BUMPER_HOLD, BACK_OFF_TIME, BACK_OFF_SPEED = 8.0, 2.0, 0.15


@dataclass
class RunLog:
    """What the figure and the scores need: poses per step, and the actions' starts."""

    t: list[float] = field(default_factory=list)
    truth: list[np.ndarray] = field(default_factory=list)
    estimate: list[np.ndarray] = field(default_factory=list)
    actions: list[tuple[float, str, np.ndarray]] = field(default_factory=list)
    events: list[tuple[float, str, np.ndarray]] = field(default_factory=list)


class BenchWorld:
    """A scenario being run: call :meth:`start` with an action, then :meth:`advance_to`."""

    def __init__(self, scenario: Scenario, rng: np.random.Generator) -> None:
        self.scenario, self.rng = scenario, rng
        self.robot_spec, self.behavior_spec = scenario.robot, scenario.behaviors
        floor = scenario.floor
        start = np.array(scenario.start) + rng.normal(0.0, 1.0, 3) * np.array(
            [START_NOISE[0], START_NOISE[0], START_NOISE[1]])
        self.sim = Simulation(floor, list(scenario.obstacles), scenario.robot, tuple(start),
                              step_time=scenario.step_time, rng=rng,
                              absent=scenario.absent_at_start)
        stack = StackSpec()
        goals = [(name, floor.place(name)) for name in scenario.goals]
        self.nav = Navigation(goals, Costmap(floor, stack.costmap, scenario.robot.radius),
                              PathFollower(scenario.robot, scenario.controller),
                              Localizer(scenario.localization, start, rng), stack)
        self.points = scan_points(*self.sim.scan(), scenario.robot.lidar_range)
        self.nav.sense(0.0, self.points)
        self.nav.compute_path(0.0)
        self.motor = 1.0
        #: The events still to happen, each with the time its trigger fired (None: not yet).
        self._pending: list[tuple[Fault, float | None]] = [(f, None) for f in scenario.faults]
        #: Obstacles on their way: (index, the shift still to go, speed in m/s).
        self._moving: list[tuple[int, np.ndarray, float]] = []
        self.recoveries_ended: list[str] = []
        self.behavior: Behavior | None = None
        self.samples: list[Telemetry] = []
        self.log = RunLog()
        self._bumped_at = -math.inf

    @property
    def time(self) -> float:
        return self.sim.time

    @property
    def finished(self) -> bool:
        return self.nav.done or self.time >= self.scenario.time_limit - 1e-9

    @property
    def reached_all(self) -> bool:
        """Every task of the scenario ended with the robot truly at its goal."""
        results = self.nav.results
        return len(results) == len(self.scenario.goals) and all(
            r.ended == "reached" for r in results)

    @property
    def ending(self) -> str:
        """``reached``, ``wrong-place`` (the robot believed it had arrived elsewhere), ``GU``
        (every task ended, one or more given up) or ``time_limit``."""
        ended = [r.ended for r in self.nav.results]
        if self.reached_all:
            return "reached"
        if "wrong-place" in ended:
            return "wrong-place"
        if "abandoned" in ended and len(ended) == len(self.scenario.goals):
            return "GU"
        return "time_limit"

    def start(self, action: str) -> None:
        """Begin ``action``; an FP while FP runs just goes on."""
        if action not in BEHAVIORS:
            raise UnknownNameError("action", action, BEHAVIORS)
        if self.behavior is not None and self.behavior.action != "FP":
            self.recoveries_ended.append(self.behavior.action)
        if action == "FP" and self.behavior is not None and self.behavior.action == "FP":
            return
        self.behavior = BEHAVIORS[action](self)
        self.log.actions.append((self.time, action, self.sim.pose))

    def stop(self) -> None:
        """Abandon the running behavior and hold still."""
        self.behavior = None

    def advance_to(self, t: float) -> None:
        while self.time + self.scenario.step_time / 2 <= t and not self.finished:
            self.step()

    def step(self) -> None:
        self._apply_events()
        behavior = self.behavior
        v, w = behavior.command() if behavior is not None and behavior.outcome is None else STOP
        since = self.time - self._bumped_at
        if self.sim.bumped and v > 0 and since > BUMPER_HOLD + BACK_OFF_TIME:
            self._bumped_at, since = self.time, 0.0
            self.nav.bumped(self.time, self.robot_spec.radius)
        drive = ((0.0, 0.0) if since < BUMPER_HOLD else
                 (-BACK_OFF_SPEED, 0.0) if since < BUMPER_HOLD + BACK_OFF_TIME else (v, w))
        before = self.sim.pose
        self.sim.step(drive[0] * self.motor, drive[1] * self.motor)
        after = self.sim.pose
        self.nav.localizer.update(before, after, self.scenario.step_time)
        self.points = scan_points(*self.sim.scan(), self.robot_spec.lidar_range)
        self.nav.sense(self.time, self.points)
        est = self.nav.pose
        mv, mw = self.sim.velocity
        sample = Telemetry(self.time, float(est[0]), float(est[1]), float(est[2]),
                           mv, mw, v, w, self.nav.published_plan, self.nav.goal)
        self.samples.append(sample)
        if behavior is not None and behavior.action == "FP" and behavior.outcome is None:
            self.nav.check_progress(sample)
        self.log.t.append(self.time)
        self.log.truth.append(after)
        self.log.estimate.append(est.copy())

    def take_samples(self) -> list[Telemetry]:
        samples, self.samples = self.samples, []
        return samples

    def _apply_events(self) -> None:
        """Fire the scenario's events whose trigger (and delay) has come, in file order, and
        move the obstacles on their way."""
        waiting: list[tuple[Fault, float | None]] = []
        for fault, fired in self._pending:
            if fired is None and self._triggered(fault):
                fired = self.time if fault.trigger.at is None else fault.trigger.at
            if fired is not None and fired + fault.trigger.delay <= self.time + 1e-9:
                self._happen(fault)
            else:
                waiting.append((fault, fired))
        self._pending = waiting
        still: list[tuple[int, np.ndarray, float]] = []
        for index, left, speed in self._moving:
            distance = float(np.hypot(*left))
            step = left if distance <= speed * self.scenario.step_time else \
                left * (speed * self.scenario.step_time / distance)
            self.sim.shift_obstacle(index, float(step[0]), float(step[1]))
            if distance > speed * self.scenario.step_time:
                still.append((index, left - step, speed))
        self._moving = still

    def _triggered(self, fault: Fault) -> bool:
        trigger = fault.trigger
        if trigger.at is not None:
            return trigger.at <= self.time + 1e-9
        if trigger.near is not None:
            pose = self.sim.pose
            return math.hypot(pose[0] - trigger.near[0], pose[1] - trigger.near[1]) \
                <= trigger.radius
        if trigger.after_task is not None:
            return len(self.nav.results) >= trigger.after_task
        return any(trigger.after_recovery in (ANY_RECOVERY, a) for a in self.recoveries_ended)

    def _happen(self, fault: Fault) -> None:
        if fault.kind == "motor":
            self.motor = fault.factor
        elif fault.kind == "kidnap":
            assert fault.to is not None
            self.sim.teleport((fault.to[0], fault.to[1], math.radians(fault.heading)))
        elif fault.kind == "wrong-way":  # follow a stale route back to the start
            self.nav.route, _ = self.nav.costmap.plan(tuple(self.nav.pose[:2]),
                                                      self.scenario.start[:2])
            self.nav.follower.reset()
        elif fault.kind in ("jump", "heading"):  # the localization's estimate jumps
            self.nav.localizer.displace(np.array([fault.dx, fault.dy,
                                                  math.radians(fault.heading)]))
        else:  # an obstacle event
            index = [o.name for o in self.scenario.obstacles].index(fault.obstacle)
            if fault.kind == "appear":
                self.sim.show_obstacle(index)
            elif fault.kind == "disappear":
                self.sim.hide_obstacle(index)
            elif fault.speed > 0:
                self._moving.append((index, np.array(fault.by), fault.speed))
            else:
                self.sim.shift_obstacle(index, *fault.by)
        self.log.events.append((self.time, fault.describe(), self.sim.pose))

    # services the behaviors use

    def end_task(self, ended: str) -> None:
        self.nav.end_task(ended, self.time)
        self.log.events.append((self.time, f"task {ended}", self.sim.pose))

    def truly_at_goal(self) -> bool:
        goal = self.nav.goal
        return goal is not None and math.hypot(goal[0] - self.sim.pose[0],
                                               goal[1] - self.sim.pose[1]) <= REACHED

    def repair(self) -> str:
        """Clear the hardware fault, if any; what was repaired ("" when nothing)."""
        if self.motor == 1.0:
            return ""
        self.motor = 1.0
        return "the motor"

    def relocalize(self) -> None:
        """Reset the estimate near the truth (AMCL reinitialized, or a person's initial pose);
        what the lidar marked from the old pose is forgotten, and the stack plans anew."""
        self.nav.localizer.relocalize(self.sim.pose)
        self.nav.costmap.clear_obstacles()
        self.nav.sense(self.time, self.points)
        self.nav.restart()
        self.nav.compute_path(self.time)

    def localization_error(self) -> tuple[float, float]:
        return self.nav.localizer.error(self.sim.pose)

    def point_ahead(self, distance: float) -> tuple[tuple[float, float], float]:
        """The point ``distance`` metres ahead on the plan from the robot, and the plan's
        heading there (straight ahead without a plan)."""
        pose, path = self.nav.pose, self.nav.path
        if path is None or len(path) < 2:
            return ((pose[0] + distance * math.cos(pose[2]),
                     pose[1] + distance * math.sin(pose[2])), float(pose[2]))
        near = int(np.argmin(np.hypot(*(path - pose[:2]).T)))
        steps = np.hypot(*np.diff(path[near:], axis=0).T)
        along = np.concatenate(([0.0], np.cumsum(steps)))
        i = min(int(np.searchsorted(along, distance)), len(along) - 1)
        j = min(near + i, len(path) - 1)
        a, b = path[max(j - 2, 0)], path[min(j + 2, len(path) - 1)]
        heading = math.atan2(b[1] - a[1], b[0] - a[0]) if np.any(a != b) else float(pose[2])
        return (float(path[j, 0]), float(path[j, 1])), heading
