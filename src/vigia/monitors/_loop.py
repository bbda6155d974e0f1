"""LD, loop detected: the robot comes back to where it was after travelling a good distance."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from vigia.monitors.base import Monitor, Symptom, parameter

if TYPE_CHECKING:
    from vigia.core.telemetry import Telemetry


@dataclass(eq=False, kw_only=True)
class LoopMonitor(Monitor):
    """Fires while the robot is within ``radius`` of a pose it left at least ``travel`` metres
    of travel ago, heading the same way (within ``heading`` radians) as it did there.

    The heading is what makes it a loop: a robot that circles, or goes to and fro and to again,
    passes the place the same way round; one whose stack turned it round to go another way (Nav2
    replans at 1 Hz, so a blockage it sees makes it retrace its steps) passes it the other way.

    ``radius`` is move_base's ``oscillation_distance`` (0.5 m). ``travel`` (3 m, vigia's choice)
    is about the length of a circle of that radius: a shorter excursion that returns is jitter,
    not a loop. The trail keeps a point every ``spacing`` metres (0.1 m) and travel is counted
    between kept points, so pose noise of a standing robot adds no travel; it remembers the last
    ``memory`` metres (50 m). A new goal starts a new trail: coming back on a new task is no loop.
    """

    kind = "LD"
    default_component = "LD"
    fields = ("t", "x", "y", "theta")

    radius: float = parameter(0.5)
    travel: float = parameter(3.0)
    spacing: float = parameter(0.1)
    memory: float = parameter(50.0)
    heading: float = parameter(math.pi / 2, high=math.pi)

    def _reset(self) -> None:
        #: Rows (travel, x, y, t, theta), travel increasing; an array, as every sample searches
        #: it.
        self._points = np.empty((0, 5))
        self._goal: tuple[float, float] | None = None

    def _check(self, s: Telemetry) -> Symptom | None:
        if s.goal != self._goal:
            self._points, self._goal = np.empty((0, 5)), s.goal
        if not len(self._points):
            self._points = np.array([[0.0, s.x, s.y, s.t, s.theta]])
            return None
        last = self._points[-1]
        travelled = last[0] + math.hypot(s.x - last[1], s.y - last[2])
        if travelled - last[0] >= self.spacing:
            kept = self._points[travelled - self._points[:, 0] <= self.memory]
            self._points = np.concatenate((kept, [[travelled, s.x, s.y, s.t, s.theta]]))
        trail = self._points
        old = trail[trail[:, 0] <= travelled - self.travel]
        if not len(old):
            return None
        turned = np.abs((old[:, 4] - s.theta + math.pi) % (2 * math.pi) - math.pi)
        gaps = np.where(turned < self.heading, np.hypot(old[:, 1] - s.x, old[:, 2] - s.y),
                        np.inf)
        i = int(np.argmin(gaps))
        if gaps[i] >= self.radius:
            return None
        loop = travelled - old[i, 0]
        return self.symptom(
            s, f"back within {gaps[i]:.2f} m of ({old[i, 1]:.2f}, {old[i, 2]:.2f}), left "
               f"{s.t - old[i, 3]:.1f} s and {loop:.2f} m of travel ago",
            distance=float(gaps[i]), travel=float(loop), seconds=float(s.t - old[i, 3]))
