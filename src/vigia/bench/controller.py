"""The reactive controller: pure pursuit along the plan, steering and slowing by the lidar.

Like Nav2's controller server with its collision monitor: it follows a lookahead point on the
path; among the headings it could take it picks the one nearest that point with room ahead (a
vector-field-histogram choice); the forward speed falls with the room left straight ahead and is
zero inside ``stop_distance``. When it has not got anywhere for ``stall_time`` seconds (stopped
at an obstacle, or dithering in a trap), it *hunts*: it turns back the way it came along the
path, drives ``hunt_distance`` and tries again, so a blocked corridor makes it wander to and fro
in front of the blockage. An obstacle the lidar cannot see it drives into.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vigia.bench.simulation import RobotSpec
from vigia.monitors.geometry import HEADINGS, MARGIN, free_distance, wrap_angle

ALL_ROUND = np.radians(np.arange(-180.0, 180.0, 15.0))


def scan_points(angles: np.ndarray, ranges: np.ndarray, range_max: float) -> np.ndarray:
    """The lidar's hits ``(N, 2)`` in the robot frame (beams that hit nothing left out)."""
    hit = ranges < range_max - 1e-6
    return np.column_stack((ranges[hit] * np.cos(angles[hit]), ranges[hit] * np.sin(angles[hit])))


@dataclass(frozen=True)
class ControllerSpec:
    lookahead: float = 0.8
    #: Room wanted in a heading before the controller takes it.
    room: float = 1.0
    slow_distance: float = 1.2
    stop_distance: float = 0.3
    turn_gain: float = 2.0
    #: Above this bearing to the lookahead point the robot turns in place.
    turn_in_place: float = math.radians(60)
    goal_tolerance: float = 0.25
    #: It hunts once it has stayed within ``stall_radius`` m for ``stall_time`` s.
    stall_radius: float = 0.15
    stall_time: float = 3.0
    hunt_distance: float = 0.8
    hunt_speed: float = 0.3
    hunt_time: float = 8.0


@dataclass
class _Hunt:
    heading: float
    start: np.ndarray
    until: float


class PathFollower:
    """Computes ``(v, w)`` from the estimated pose, the plan and the scan, one step at a time."""

    def __init__(self, robot: RobotSpec, spec: ControllerSpec) -> None:
        self.robot, self.spec = robot, spec
        self.half_width = robot.radius + MARGIN
        self._index = 0
        self._hunt: _Hunt | None = None
        self._anchor: tuple[float, float, float] | None = None

    def reset(self) -> None:
        """Forget the progress along the path and any hunt (a new path, a recovery)."""
        self._index = 0
        self._hunt = None
        self._anchor = None

    def lookahead_point(self, pose: np.ndarray, path: np.ndarray) -> np.ndarray:
        """The first path point ``lookahead`` beyond the nearest one (searching forwards only)."""
        window = path[self._index:self._index + 60]
        near = self._index + int(np.argmin(np.hypot(*(window - pose[:2]).T)))
        self._index = near
        ahead = np.hypot(*(path[near:] - pose[:2]).T)
        beyond = np.flatnonzero(ahead >= self.spec.lookahead)
        return path[near + int(beyond[0])] if beyond.size else path[-1]

    def command(self, pose: np.ndarray, path: np.ndarray, points: np.ndarray, t: float
                ) -> tuple[float, float]:
        """The command at time ``t`` for the robot at ``pose`` with lidar hits ``points``."""
        spec, robot = self.spec, self.robot
        if self._hunt is not None:
            hunt = self._hunt
            if t < hunt.until and math.hypot(*(pose[:2] - hunt.start[:2])) < spec.hunt_distance:
                return self._drive(wrap_angle(hunt.heading - pose[2]), spec.hunt_speed, points)
            self._hunt = None
        target = self.lookahead_point(pose, path)
        to_goal = math.hypot(*(path[-1] - pose[:2]))
        bearing = wrap_angle(math.atan2(target[1] - pose[1], target[0] - pose[0]) - pose[2])
        if abs(bearing) > spec.turn_in_place:
            return 0.0, math.copysign(0.8 * robot.max_turn, bearing)
        room = free_distance(points, HEADINGS, self.half_width, robot.lidar_range)
        wanted = min(spec.room, max(to_goal, 0.3))
        open_ = np.flatnonzero(room >= wanted)
        heading = float(HEADINGS[open_[np.argmin(np.abs(HEADINGS[open_] - bearing))]]
                        if open_.size else HEADINGS[np.argmax(room)])
        if self._stalled(pose, t):
            back = self._behind(pose, path, spec.hunt_distance + 0.2)
            self._hunt = _Hunt(math.atan2(back[1] - pose[1], back[0] - pose[0]), pose.copy(),
                               t + spec.hunt_time)
        return self._drive(heading, min(robot.max_speed, max(0.6 * to_goal, 0.05)), points)

    def _behind(self, pose: np.ndarray, path: np.ndarray, distance: float) -> np.ndarray:
        """The path point ``distance`` back along the path from the nearest one (the way the
        robot came, known to be free); the path's start when it is nearer."""
        steps = np.hypot(*np.diff(path[:self._index + 1], axis=0).T)[::-1]
        back = np.flatnonzero(np.cumsum(steps) >= distance)
        return path[self._index - int(back[0]) - 1] if back.size else path[0]

    def _stalled(self, pose: np.ndarray, t: float) -> bool:
        """Whether the robot has stayed within ``stall_radius`` for ``stall_time`` s."""
        if self._anchor is None or math.hypot(*(pose[:2] - self._anchor[1:])) > \
                self.spec.stall_radius:
            self._anchor = (t, float(pose[0]), float(pose[1]))
        if t - self._anchor[0] < self.spec.stall_time:
            return False
        self._anchor = None
        return True

    def _ahead(self, points: np.ndarray) -> float:
        return float(free_distance(points, np.zeros(1), self.half_width,
                                   self.robot.lidar_range)[0])

    def _drive(self, heading: float, speed: float, points: np.ndarray) -> tuple[float, float]:
        """Turn towards ``heading`` (robot frame), forward at up to ``speed`` as room allows."""
        spec, turn = self.spec, self.robot.max_turn
        w = float(np.clip(spec.turn_gain * heading, -turn, turn))
        if abs(heading) > spec.turn_in_place:
            return 0.0, w
        room = (self._ahead(points) - spec.stop_distance) / (spec.slow_distance
                                                             - spec.stop_distance)
        return speed * float(np.clip(room, 0.0, 1.0)) * max(0.0, math.cos(heading)), w
