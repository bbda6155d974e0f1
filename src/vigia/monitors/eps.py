"""EPS, position error while stopped: the robot should progress but has not moved."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from vigia.monitors.base import TIME_RESOLUTION, Monitor, Symptom, parameter

if TYPE_CHECKING:
    from vigia.core.telemetry import Telemetry


@dataclass(eq=False, kw_only=True)
class ProgressMonitor(Monitor):
    """Fires while the robot should be progressing but has not moved ``radius`` metres in
    ``time_allowance`` seconds: Nav2's ``SimpleProgressChecker``, whose defaults these are
    (``required_movement_radius`` 0.5 m, ``movement_time_allowance`` 10 s).

    The robot *should progress* while it has a goal farther than ``goal_tolerance`` (Nav2's
    ``SimpleGoalChecker`` ``xy_goal_tolerance``, 0.25 m) or, with no goal known, while it is
    commanded forward faster than ``min_command`` m/s. Otherwise the baseline pose follows the
    robot and nothing fires. Once fired it fires at every sample until the robot gets ``radius``
    from the baseline pose.
    """

    kind = "EPS"
    default_component = "EPS"
    fields = ("t", "x", "y")  # v_cmd only matters without a goal, and is checked there

    radius: float = parameter(0.5)
    time_allowance: float = parameter(10.0)
    goal_tolerance: float = parameter(0.25)
    min_command: float = parameter(0.01)

    def _reset(self) -> None:
        self._base: tuple[float, float, float] | None = None

    def _expectation(self, s: Telemetry) -> str | None:
        """Why the robot should be progressing now, or ``None`` when it need not."""
        if s.goal is not None:
            to_goal = math.hypot(s.goal[0] - s.x, s.goal[1] - s.y)
            return f"the goal is {to_goal:.2f} m away" if to_goal > self.goal_tolerance else None
        if math.isfinite(s.v_cmd) and abs(s.v_cmd) > self.min_command:
            return f"commanded {s.v_cmd:.2f} m/s"
        return None

    def _check(self, s: Telemetry) -> Symptom | None:
        expected = self._expectation(s)
        if (expected is None or self._base is None
                or math.hypot(s.x - self._base[1], s.y - self._base[2]) > self.radius):
            self._base = (s.t, s.x, s.y)
            return None
        stuck = s.t - self._base[0]
        if stuck <= self.time_allowance + TIME_RESOLUTION:
            return None
        moved = math.hypot(s.x - self._base[1], s.y - self._base[2])
        return self.symptom(
            s, f"moved {moved:.2f} m in {stuck:.1f} s (needs {self.radius:g} m in "
               f"{self.time_allowance:g} s) while {expected}",
            moved=moved, seconds=stuck)
