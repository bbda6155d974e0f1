"""The seven actions of the paper's Table 2 as bench behaviors, one class each.

A behavior is made when its action starts and gives the drive command of every simulation step
until it sets :attr:`Behavior.outcome` (Follow Path never does: it lasts as long as the supervisor
keeps choosing it). Durations are the bench's, chosen to be near what the actions take on an
indoor robot and listed in :class:`BehaviorSpec`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, replace
from typing import ClassVar, Protocol

import numpy as np

from vigia.bench.controller import MARGIN, PathFollower
from vigia.bench.navigation import Navigation
from vigia.bench.simulation import RobotSpec, Simulation
from vigia.core.telemetry import ActionOutcome
from vigia.monitors.geometry import freer_side, wrap_angle

Command = tuple[float, float]
STOP: Command = (0.0, 0.0)


@dataclass(frozen=True)
class BehaviorSpec:
    """Timing and geometry of the recovery actions."""

    #: Go Opening: squeeze past with smaller margins for at most ``go_time`` s; through once
    #: ``go_pass`` m further along the path.
    go_time: float = 12.0
    go_pass: float = 1.0
    go_speed: float = 0.2
    #: New Path: thinking time, and the disc marked blocked ahead on the path.
    replan_time: float = 2.0
    block_ahead: float = 0.4
    block_radius: float = 0.8
    relocalize_time: float = 3.0
    #: Move Away: back off this far, then turn away this much towards the freer side; done
    #: after ``move_away_time`` s whatever it got.
    back_off: float = 0.6
    turn_away: float = math.radians(90)
    move_away_time: float = 15.0
    #: Send Help: how long until someone comes and clears a hardware fault.
    help_delay: float = 20.0
    give_up_time: float = 1.0
    #: Follow Path, lost: how often the robot looks around for landmarks.
    look_period: float = 10.0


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

    @property
    def scenario(self) -> _Steps: ...
    @property
    def time(self) -> float: ...
    def end_task(self, ended: str) -> None: ...
    def truly_at_goal(self) -> bool: ...
    def repair(self) -> str: ...
    def relocalize(self) -> None: ...
    def mark_seen(self, reach: float) -> None: ...
    def localization_error(self) -> tuple[float, float]: ...
    def point_ahead(self, distance: float) -> tuple[float, float]: ...


class Behavior(ABC):
    """One action being carried out; ``outcome`` is set when it is done."""

    action: ClassVar[str]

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


class FollowPath(Behavior):
    """FP: follow the plan to the current goal; close the task on arrival, take the next.

    While its localization has lost track (it knows when its scans stop matching the map), the
    robot turns a full circle in place every ``look_period`` s to find landmarks, as Xavier did.
    """

    action = "FP"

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
        if nav.route is None and not nav.replan():
            return STOP
        assert nav.route is not None
        return nav.follower.command(nav.pose, nav.route, world.points, world.time)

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
    """GO: squeeze through an opening the controller's margins refuse; BO once past it."""

    action = "GO"

    def __init__(self, world: World) -> None:
        super().__init__(world)
        robot = world.robot_spec
        controller = replace(world.nav.follower.spec, room=0.4, slow_distance=0.5,
                             stop_distance=0.05)
        self.squeeze = PathFollower(replace(robot, max_speed=self.spec.go_speed), controller)
        self.squeeze.half_width = robot.radius + 0.01
        self.start_to_go = world.nav.to_go()

    def command(self) -> Command:
        nav, spec = self.world.nav, self.spec
        if nav.path is None or nav.done:
            return self.finish("no path to go along")
        gained = self.start_to_go - nav.to_go()
        if gained >= spec.go_pass:
            return self.finish(f"through the opening: {gained:.2f} m further along the path",
                               "BO")
        if self.elapsed >= spec.go_time:
            return self.finish(f"no way through: {gained:.2f} m gained in {spec.go_time:g} s")
        return self.squeeze.command(nav.pose, nav.path, self.world.points, self.world.time)


class NewPath(Behavior):
    """NP: mark what the robot met as blocked (the stretch of path just ahead, and what the
    lidar sees near it) and plan around it; ALT if a route exists (else the old plan stays)."""

    action = "NP"

    def command(self) -> Command:
        if self.elapsed < self.spec.replan_time:
            return STOP
        nav, spec = self.world.nav, self.spec
        ahead = self.world.point_ahead(spec.block_ahead + spec.block_radius)
        nav.planner.mark_blocked(*ahead, spec.block_radius)
        self.world.mark_seen(spec.block_ahead + 2 * spec.block_radius)
        if nav.try_replan():
            return self.finish(f"new route of {nav.to_go():.1f} m around ({ahead[0]:.1f}, "
                               f"{ahead[1]:.1f})", "ALT")
        return self.finish(f"no route around ({ahead[0]:.1f}, {ahead[1]:.1f})")


class Relocalize(Behavior):
    """RL: stand still while another method (a global localization) finds the robot; replan if
    that puts it more than ``REJOIN`` m off its path."""

    action = "RL"

    def command(self) -> Command:
        if self.elapsed < self.spec.relocalize_time:
            return STOP
        before = self.world.localization_error()
        self.world.relocalize()
        return self.finish(f"relocalized (the estimate was {before[0]:.2f} m, "
                           f"{math.degrees(before[1]):.0f} deg off)")


class MoveAway(Behavior):
    """MA: back off, then turn away towards the freer side."""

    action = "MA"

    def __init__(self, world: World) -> None:
        super().__init__(world)
        self.origin = world.nav.pose.copy()
        self.heading: float | None = None

    def command(self) -> Command:
        world, spec = self.world, self.spec
        pose = world.nav.pose
        backed = math.hypot(*(pose[:2] - self.origin[:2]))
        if self.heading is None:
            if backed < spec.back_off and self.elapsed < 2 * spec.back_off / 0.2:
                return -0.2, 0.0
            self.heading = pose[2] + spec.turn_away * freer_side(
                world.points, world.robot_spec.radius + MARGIN, world.robot_spec.lidar_range)
        error = wrap_angle(self.heading - pose[2])
        if abs(error) < 0.05 or self.elapsed > spec.move_away_time:
            return self.finish(f"backed off {backed:.2f} m and turned "
                               f"{'left' if self.heading > pose[2] else 'right'}")
        turn = world.robot_spec.max_turn
        return 0.0, float(np.clip(2.0 * error, -turn, turn))


class SendHelp(Behavior):
    """SH: call for assistance and wait; whoever comes repairs a hardware fault, tells the robot
    where it is and points it the right way (it cannot move what blocks the path)."""

    action = "SH"

    def command(self) -> Command:
        if self.elapsed < self.spec.help_delay:
            return STOP
        repaired = self.world.repair()
        self.world.nav.localizer.relocalize(self.world.sim.pose)
        self.world.nav.replan()
        return self.finish(f"help came after {self.spec.help_delay:g} s"
                           + (f" and repaired {repaired}" if repaired else ", nothing to repair"))


class GiveUp(Behavior):
    """GU: abandon the current task and take the next one."""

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


BEHAVIORS: dict[str, type[Behavior]] = {
    cls.action: cls
    for cls in (FollowPath, NewPath, Relocalize, GoOpening, MoveAway, SendHelp, GiveUp)
}
