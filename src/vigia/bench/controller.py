"""The reactive controller: pure pursuit along the plan, steering and slowing by the lidar.

Like Nav2's controller server with its collision monitor: it follows a lookahead point on the
path; among the headings it could take it picks the one nearest that point with room ahead (a
vector-field-histogram choice); the forward speed falls with the room left straight ahead and is
zero inside ``stop_distance``. It does nothing clever when it gets nowhere: it stands before what
blocks it (the stack's progress checker then reports the failure), and an obstacle the lidar
cannot see it drives into. (Until issue 10 it *hunted*, driving 0.8 m back and trying again: more
than the progress checker's 0.5 m, so a navigator reading the checker never saw a failure.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vigia.bench.simulation import RobotSpec
from vigia.monitors.geometry import HEADINGS, MARGIN, free_distance, wrap_angle

ALL_ROUND = np.radians(np.arange(-180.0, 180.0, 15.0))
#: Straight ahead among :data:`HEADINGS` (its room is the slowing's, computed once a step).
AHEAD = int(np.flatnonzero(HEADINGS == 0.0)[0])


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


class PathFollower:
    """Computes ``(v, w)`` from the estimated pose, the plan and the scan, one step at a time."""

    def __init__(self, robot: RobotSpec, spec: ControllerSpec) -> None:
        self.robot, self.spec = robot, spec
        self.half_width = robot.radius + MARGIN
        self._index = 0

    def reset(self) -> None:
        """Forget the progress along the path (a new path, a recovery)."""
        self._index = 0

    def lookahead_point(self, pose: np.ndarray, path: np.ndarray) -> np.ndarray:
        """The first path point ``lookahead`` beyond the nearest one (searching forwards only)."""
        window = path[self._index:self._index + 60]
        near = self._index + int(np.argmin(np.hypot(*(window - pose[:2]).T)))
        self._index = near
        ahead = np.hypot(*(path[near:] - pose[:2]).T)
        beyond = np.flatnonzero(ahead >= self.spec.lookahead)
        return path[near + int(beyond[0])] if beyond.size else path[-1]

    def command(self, pose: np.ndarray, path: np.ndarray, points: np.ndarray
                ) -> tuple[float, float]:
        """The command for the robot at ``pose`` with lidar hits ``points``."""
        spec, robot = self.spec, self.robot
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
        return self._drive(heading, min(robot.max_speed, max(0.6 * to_goal, 0.05)),
                           float(room[AHEAD]))

    def _drive(self, heading: float, speed: float, ahead: float) -> tuple[float, float]:
        """Turn towards ``heading`` (robot frame), forward at up to ``speed`` as the room
        ``ahead`` (straight ahead) allows."""
        spec, turn = self.spec, self.robot.max_turn
        w = float(np.clip(spec.turn_gain * heading, -turn, turn))
        if abs(heading) > spec.turn_in_place:
            return 0.0, w
        room = (ahead - spec.stop_distance) / (spec.slow_distance - spec.stop_distance)
        return speed * float(np.clip(room, 0.0, 1.0)) * max(0.0, math.cos(heading)), w
