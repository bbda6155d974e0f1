"""The actions the bench's navigation stack carries out, one class each.

Two kinds, both started by name through the adapter:

- the seven actions of the paper's Table 2 (FP, NP, RL, GO, MA, SH, GU), each done through the
  stack's own interface as it would be on Nav2: FP is the stack navigating with its 1 Hz
  replanning; NP a new path with the blockage marked in the costmap; GO the controller with its
  margins cut; MA a BackUp then a Spin; RL AMCL's reinitialization; SH a request for help; GU a
  cancel of the task;
- Nav2's own behaviors, as its default tree calls them (``spin``, ``backup``, ``wait``,
  ``clear-local``, ``clear-global``, ``clear``): what the ``nav2`` baselines run. Their numbers are
  the tree's (``nav2_bt_navigator/behavior_trees/navigate_to_pose_w_replanning_and_recovery.xml``)
  and the behavior server's (``nav2_bringup/params/nav2_params.yaml``, ``behavior_server``).

A behavior is made when its action starts and gives the drive command of every simulation step
until it sets :attr:`Behavior.outcome` (Follow Path never does: it lasts as long as the supervisor
keeps choosing it). The recovery actions' durations are the bench's, near what they take on an
indoor robot, listed in :class:`BehaviorSpec`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, replace
from typing import ClassVar, Protocol

import numpy as np

from vigia.bench.controller import MARGIN, PathFollower
from vigia.bench.navigation import STOP, Command, Navigation
from vigia.bench.simulation import RobotSpec, Simulation
from vigia.core.telemetry import ActionOutcome
from vigia.monitors.geometry import freer_side, wrap_angle


@dataclass(frozen=True)
class BehaviorSpec:
    """Timing and geometry of the recovery actions."""

    #: Go Opening: squeeze past with smaller margins for at most ``go_time`` s; through once
    #: ``go_pass`` m further along the path than the robot has been in the last ``go_memory``
    #: s (so backing off and driving back up to the blockage is no way through).
    go_time: float = 12.0
    go_pass: float = 1.0
    go_speed: float = 0.2
    go_memory: float = 30.0
    #: New Path: thinking time; a blockage met ``block_ahead`` m ahead of the robot's front on
    #: the path is marked as a band ``block_depth`` m deep across the free space there, out to
    #: the walls or ``block_span`` m each side of the path, whichever is nearer.
    replan_time: float = 2.0
    block_ahead: float = 0.35
    block_depth: float = 0.3
    block_span: float = 1.5
    #: What counts as met: a bumper contact of the last ``block_memory`` s, or a lidar return
    #: off the walls, within ``block_near`` m of that point.
    block_memory: float = 60.0
    block_near: float = 0.6
    relocalize_time: float = 3.0
    #: Move Away: back off this far, then turn away this much towards the freer side; done
    #: after ``move_away_time`` s whatever it got.
    back_off: float = 0.6
    back_off_speed: float = 0.2
    turn_away: float = math.radians(90)
    move_away_time: float = 15.0
    #: Send Help: how long until someone comes and clears a hardware fault.
    help_delay: float = 20.0
    give_up_time: float = 1.0
    #: Follow Path, lost: how often the robot looks around for landmarks.
    look_period: float = 10.0


@dataclass(frozen=True)
class Nav2Spec:
    """Nav2's recovery behaviors as its default tree calls them (jazzy): ``Spin
    spin_dist="1.57"``, ``Wait wait_duration="5.0"``, ``BackUp backup_dist="0.30"
    backup_speed="0.15"`` (humble's tree had 0.05 m/s; raised in Nav2 PR #4501), each BT node's
    ``time_allowance`` default 10 s; the behavior server turns at ``max_rotational_vel: 1.0``."""

    spin_dist: float = 1.57
    wait_duration: float = 5.0
    backup_dist: float = 0.30
    backup_speed: float = 0.15
    time_allowance: float = 10.0
    max_rotational_vel: float = 1.0


NAV2 = Nav2Spec()


class _Steps(Protocol):
    step_time: float


class World(Protocol):
    """What a behavior reads and does of the world it runs in
    (:class:`vigia.bench.world.BenchWorld`, which makes the behaviors)."""

    behavior_spec: BehaviorSpec
    robot_spec: RobotSpec
    nav: Navigation
    sim: Simulation
    points: np.ndarray
    behavior: Behavior | None

    @property
    def scenario(self) -> _Steps: ...
    @property
    def time(self) -> float: ...
    def end_task(self, ended: str) -> None: ...
    def truly_at_goal(self) -> bool: ...
    def repair(self) -> str: ...
    def relocalize(self) -> None: ...
    def localization_error(self) -> tuple[float, float]: ...
    def point_ahead(self, distance: float) -> tuple[tuple[float, float], float]: ...


class Behavior(ABC):
    """One action being carried out; ``outcome`` is set when it is done."""

    action: ClassVar[str]
    #: Whether Follow Path after it is a new FollowPath (fresh progress checker, controller on
    #: the published plan); a clearing inside Nav2's pipeline (``-Context``) is not.
    restarts_following: ClassVar[bool] = True

    def __init__(self, world: World) -> None:
        self.world = world
        self.spec = world.behavior_spec
        self.started = world.time
        self.outcome: ActionOutcome | None = None

    @property
    def elapsed(self) -> float:
        return self.world.time - self.started

    def finish(self, note: str, *components: str) -> Command:
        self.outcome = ActionOutcome(frozenset(components), note)
        return STOP

    @abstractmethod
    def command(self) -> Command:
        """The drive command for the next simulation step."""


# -- Nav2's behaviors ------------------------------------------------------------------------


class Spin(Behavior):
    """Nav2's Spin: turn ``angle`` radians in place (counter-clockwise when positive)."""

    action = "spin"

    def __init__(self, world: World, angle: float = NAV2.spin_dist) -> None:
        super().__init__(world)
        self.angle = angle
        self.turned, self.last = 0.0, float(world.nav.pose[2])

    def command(self) -> Command:
        heading = float(self.world.nav.pose[2])
        self.turned += wrap_angle(heading - self.last) * math.copysign(1.0, self.angle)
        self.last = heading
        left = abs(self.angle) - self.turned
        if left <= 0.02:
            return self.finish(f"spun {self.turned:.2f} rad")
        if self.elapsed >= NAV2.time_allowance:
            return self.finish(f"spin timed out after {self.turned:.2f} rad")
        speed = min(NAV2.max_rotational_vel, self.world.robot_spec.max_turn, max(0.4, 2 * left))
        return 0.0, math.copysign(speed, self.angle)


class BackUp(Behavior):
    """Nav2's BackUp: drive ``distance`` metres straight back at ``speed``."""

    action = "backup"

    def __init__(self, world: World, distance: float = NAV2.backup_dist,
                 speed: float = NAV2.backup_speed) -> None:
        super().__init__(world)
        self.distance, self.speed = distance, speed
        self.origin = world.nav.pose[:2].copy()

    @property
    def backed(self) -> float:
        return math.hypot(*(self.world.nav.pose[:2] - self.origin))

    def command(self) -> Command:
        if self.backed >= self.distance:
            return self.finish(f"backed up {self.backed:.2f} m")
        if self.elapsed >= max(NAV2.time_allowance, 2 * self.distance / self.speed):
            return self.finish(f"backup timed out after {self.backed:.2f} m")
        return -self.speed, 0.0


class Wait(Behavior):
    """Nav2's Wait: hold still ``wait_duration`` seconds."""

    action = "wait"

    def command(self) -> Command:
        if self.elapsed >= NAV2.wait_duration:
            return self.finish(f"waited {NAV2.wait_duration:g} s")
        return STOP


class ClearCostmap(Behavior):
    """Nav2's ClearEntireCostmap of the global costmap (``clear-global``), the local one
    (``clear-local``: the bench's controller reads the latest scan, which a clearing cannot
    change, so nothing), or both (``clear``, the tree's ``ClearingActions``). Then the path is
    recomputed, as the tree's next ComputePathToPose does; ALT when there is one (a clearing
    counts as New Path in the robot model, see :mod:`vigia.bench.navigators`)."""

    action = "clear"
    clears_global: ClassVar[bool] = True

    def command(self) -> Command:
        nav = self.world.nav
        if self.clears_global:
            nav.costmap.clear()
        if self.restarts_following:
            nav.restart()
        if nav.compute_path(self.world.time):
            return self.finish("costmap cleared; a path to the goal", "ALT")
        return self.finish("costmap cleared; still no path to the goal")


class ClearGlobalCostmap(ClearCostmap):
    action = "clear-global"
    restarts_following = False


class ClearLocalCostmap(ClearCostmap):
    action = "clear-local"
    clears_global = False
    restarts_following = False


# -- the robot model's actions ---------------------------------------------------------------


class FollowPath(Behavior):
    """FP: the stack navigates to the current goal with its own replanning (see
    :mod:`vigia.bench.navigation`); the task closes on arrival and the next is taken.

    While its localization has lost track (it knows when its scans stop matching the map), the
    robot turns a full circle in place every ``look_period`` s to find landmarks, as Xavier did.
    """

    action = "FP"

    def __init__(self, world: World) -> None:
        super().__init__(world)
        if world.behavior is None or world.behavior.restarts_following:
            world.nav.restart()

    def command(self) -> Command:
        world, nav = self.world, self.world.nav
        if nav.done:
            return STOP
        look = self._look()
        if look is not None:
            return look
        if nav.arrived():
            world.end_task("reached" if world.truly_at_goal() else "wrong-place")
            return STOP
        return nav.follow(world.time, world.points)

    def _look(self) -> Command | None:
        nav, spec, t = self.world.nav, self.spec, self.world.time
        if nav.looking is None:
            if nav.localizer.tracking or t - nav.looked_at < spec.look_period:
                return None
            nav.looking, nav.looked_at = 0.0, t
        nav.looking += abs(self.world.sim.velocity[1]) * self.world.scenario.step_time
        if nav.looking >= 2 * math.pi:
            nav.looking, nav.looked_at = None, t
            nav.follower.reset()
            return None
        return 0.0, 0.8 * self.world.robot_spec.max_turn


class GoOpening(Behavior):
    """GO: squeeze on along the path with the controller's margins cut; BO once ``go_pass`` m
    further along than the robot has been lately (past where it was stopped)."""

    action = "GO"

    def __init__(self, world: World) -> None:
        super().__init__(world)
        robot = world.robot_spec
        controller = replace(world.nav.follower.spec, room=0.4, slow_distance=0.5,
                             stop_distance=0.05)
        self.squeeze = PathFollower(replace(robot, max_speed=self.spec.go_speed), controller)
        self.squeeze.half_width = robot.radius + 0.01
        nav = world.nav
        recent = [d for t, d in nav.to_go_history if t >= world.time - self.spec.go_memory]
        self.best = min([nav.to_go(), *recent])

    def command(self) -> Command:
        nav, spec = self.world.nav, self.spec
        if nav.path is None or nav.done:
            return self.finish("no path to go along")
        gained = self.best - nav.to_go()
        if gained >= spec.go_pass:
            return self.finish(f"through the opening: {gained:.2f} m further along the path "
                               "than it had been", "BO")
        if self.elapsed >= spec.go_time:
            return self.finish(f"no way through: {max(gained, 0.0):.2f} m past where it had "
                               f"been in {spec.go_time:g} s")
        return self.squeeze.command(nav.pose, nav.path, self.world.points)


class NewPath(Behavior):
    """NP: mark the blockage the robot met in the costmap and plan around it; ALT if a route
    exists.

    The blockage is what the robot met just ahead on its path: where its bumper touched
    something lately, or what its lidar sees there that is not a wall. The mark is a band across
    the free space there, out to the walls on either side (so it spans a corridor of any width),
    ``block_depth`` deep. A robot that met nothing marks nothing and only plans anew. A mark that
    would leave no route at all is not kept (the old plan stays and there is no ALT): NP never
    seals the only way to the goal for good."""

    action = "NP"

    def command(self) -> Command:
        if self.elapsed < self.spec.replan_time:
            return STOP
        world, nav, spec = self.world, self.world.nav, self.spec
        where, direction = world.point_ahead(world.robot_spec.radius + spec.block_ahead)
        met = nav.blockage(world.time, where, world.points, spec.block_memory,
                           spec.block_near)
        before = nav.costmap.marks.copy()
        if met is not None:
            nav.costmap.mark(nav.costmap.band(met, direction, spec.block_depth,
                                              spec.block_span))
        nav.restart()
        what = ("nothing met to mark" if met is None
                else f"round the blockage at ({met[0]:.1f}, {met[1]:.1f})")
        if nav.try_replan(world.time):
            return self.finish(f"new route of {nav.to_go():.1f} m, {what}", "ALT")
        nav.costmap.set_marks(before)
        return self.finish(f"no route, {what}")


class Relocalize(Behavior):
    """RL: AMCL's ``reinitialize_global_localization``: stand still while the particles spread
    over the map converge on the robot; then forget what the lidar marked from the old pose
    and plan from the new one."""

    action = "RL"

    def command(self) -> Command:
        if self.elapsed < self.spec.relocalize_time:
            return STOP
        before = self.world.localization_error()
        self.world.relocalize()
        return self.finish(f"relocalized (the estimate was {before[0]:.2f} m, "
                           f"{math.degrees(before[1]):.0f} deg off)")


class MoveAway(Behavior):
    """MA: a BackUp of ``back_off`` m, then a Spin of ``turn_away`` towards the freer side."""

    action = "MA"

    def __init__(self, world: World) -> None:
        super().__init__(world)
        self.backup = BackUp(world, self.spec.back_off, self.spec.back_off_speed)
        self.spin: Spin | None = None

    def command(self) -> Command:
        world, spec = self.world, self.spec
        if self.elapsed > spec.move_away_time:
            return self.finish(f"move away timed out after backing off {self.backup.backed:.2f} m")
        if self.spin is None:
            command = self.backup.command()
            if self.backup.outcome is None:
                return command
            self.spin = Spin(world, spec.turn_away * freer_side(
                world.points, world.robot_spec.radius + MARGIN, world.robot_spec.lidar_range))
        command = self.spin.command()
        if self.spin.outcome is None:
            return command
        return self.finish(f"backed off {self.backup.backed:.2f} m and turned "
                           f"{'left' if self.spin.angle > 0 else 'right'}")


class SendHelp(Behavior):
    """SH: call for assistance and wait; whoever comes repairs a hardware fault, tells the robot
    where it is and points it the right way (it cannot move what blocks the path)."""

    action = "SH"

    def command(self) -> Command:
        if self.elapsed < self.spec.help_delay:
            return STOP
        repaired = self.world.repair()
        self.world.relocalize()
        return self.finish(f"help came after {self.spec.help_delay:g} s"
                           + (f" and repaired {repaired}" if repaired else ", nothing to repair"))


class GiveUp(Behavior):
    """GU: cancel the current task and take the next one."""

    action = "GU"

    def command(self) -> Command:
        if self.elapsed < self.spec.give_up_time:
            return STOP
        nav = self.world.nav
        if nav.done:
            return self.finish("no task to give up")
        place = nav.goals[nav.index][0]
        self.world.end_task("abandoned")
        return self.finish(f"gave up the task to {place!r}")


#: The robot model's actions (Table 2 of the paper).
MODEL_ACTIONS: dict[str, type[Behavior]] = {
    cls.action: cls
    for cls in (FollowPath, NewPath, Relocalize, GoOpening, MoveAway, SendHelp, GiveUp)
}
#: Nav2's behaviors as its default tree calls them (what the nav2 baselines run).
STACK_BEHAVIORS: dict[str, type[Behavior]] = {
    cls.action: cls
    for cls in (Spin, BackUp, Wait, ClearCostmap, ClearGlobalCostmap, ClearLocalCostmap)
}
#: Every action the bench's stack can be started with, by name.
BEHAVIORS: dict[str, type[Behavior]] = {**MODEL_ACTIONS, **STACK_BEHAVIORS}
