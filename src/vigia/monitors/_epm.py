"""EPM, position error while moving: the robot moves but makes little progress along its path."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from vigia.monitors.base import TIME_RESOLUTION, Monitor, Symptom, parameter
from vigia.monitors.geometry import distance_to_go

if TYPE_CHECKING:
    from vigia.core.telemetry import Telemetry


@dataclass(eq=False, kw_only=True)
class MotionProgressMonitor(Monitor):
    """Fires while, over the last ``window`` seconds, the robot moved (mean measured speed at
    least ``min_speed``) but its distance to go along the plan shrank by less than ``ratio``
    of what the commanded forward speed predicts (its integral over the window), provided that
    prediction is at least ``min_expected`` metres.

    No published monitor fixes these; they are vigia's: a 5 s window (half of Nav2's progress
    time allowance, so EPM speaks before EPS would), ratio 0.25, ``min_expected`` 0.5 m (Nav2's
    progress radius: less commanded travel than that is too little to judge) and ``min_speed``
    0.05 m/s (below it the robot is stopped: EPS's case). The distance to go is measured along
    the plan, or straight to the goal when there is no plan; with neither, EPM cannot judge and
    its window restarts, as it does on a new goal. Progress is summed step by step, each step
    measured along the plan of its later sample from the earlier sample's position: a stack that
    replans a longer way round (Nav2 does at 1 Hz) is not losing ground, while a robot moving
    away from its goal along the published plan is.
    """

    kind = "EPM"
    default_component = "EPM"
    fields = ("t", "x", "y", "v", "v_cmd")

    window: float = parameter(5.0)
    ratio: float = parameter(0.25, high=1.0)
    min_expected: float = parameter(0.5)
    min_speed: float = parameter(0.05)

    def _reset(self) -> None:
        #: (t, progress so far, commanded forward speed, measured speed) per sample.
        self._trail: deque[tuple[float, float, float, float]] = deque()
        self._goal: tuple[float, float] | None = None
        self._last: Telemetry | None = None

    def _check(self, s: Telemetry) -> Symptom | None:
        to_go = distance_to_go(s)
        last, self._last = self._last, s
        if s.goal != self._goal:  # a new task: progress towards the old goal says nothing
            self._goal = s.goal
            self._trail.clear()
        if to_go is None:
            self._trail.clear()
            return None
        if self._trail and last is not None:
            before = distance_to_go(replace(s, x=last.x, y=last.y))
            done = self._trail[-1][1] + (0.0 if before is None else before - to_go)
        else:
            done = 0.0
        self._trail.append((s.t, done, max(s.v_cmd, 0.0), abs(s.v)))
        while len(self._trail) > 2 and s.t - self._trail[1][0] >= self.window - TIME_RESOLUTION:
            self._trail.popleft()
        span = s.t - self._trail[0][0]
        if span < self.window - TIME_RESOLUTION:
            return None
        trail = np.array(self._trail)
        dts = np.diff(trail[:, 0])
        expected = float(dts @ trail[:-1, 2])
        mean_speed = float(dts @ trail[:-1, 3]) / span
        progress = done - self._trail[0][1]
        if (expected < self.min_expected or mean_speed < self.min_speed
                or progress >= self.ratio * expected):
            return None
        return self.symptom(
            s, f"progressed {progress:.2f} m along the path in {span:.1f} s, "
               f"{100 * progress / expected:.0f}% of the {expected:.2f} m commanded, "
               f"while moving at {mean_speed:.2f} m/s",
            progress=progress, expected=expected, speed=mean_speed, seconds=span)

