"""NVP, no valid path: the stack has a goal but its planner finds no route to it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from vigia.monitors.base import TIME_RESOLUTION, Monitor, Symptom, parameter

if TYPE_CHECKING:
    from vigia.core.telemetry import Telemetry


@dataclass(eq=False, kw_only=True)
class NoPathMonitor(Monitor):
    """Fires while the robot has a goal and its published plan has been empty (the stack's
    planner failed: Nav2's ``ComputePathToPose`` ``NO_VALID_PATH``) for ``time_allowance``
    seconds. A plan that is not known at all (``path`` ``None``: a bag without a plan topic)
    says nothing.

    ``time_allowance`` 1 s is one period of Nav2's 1 Hz replanning (``RateController
    hz="1.0"``): the failure outlived a replan, so it is the costmap's verdict, not one cycle's.
    This is the paper's seventh observation of Table 3 (NNA, "non navigable alternative",
    from the environment), named after Nav2's error so as not to clash with the state component.
    """

    kind = "NVP"
    default_component = "NVP"
    fields = ("t", "x", "y")  # a sample with a broken pose is bad telemetry, as for EPS

    time_allowance: float = parameter(1.0)

    def _reset(self) -> None:
        self._since: float | None = None  # when the plan became empty

    def _check(self, s: Telemetry) -> Symptom | None:
        if s.goal is None or s.path is None or len(s.path) > 0:
            self._since = None
            return None
        if self._since is None:
            self._since = s.t
        waited = s.t - self._since
        if waited < self.time_allowance - TIME_RESOLUTION:
            return None
        return self.symptom(s, f"no valid path to the goal ({s.goal[0]:.2f}, {s.goal[1]:.2f}) "
                               f"for {waited:.1f} s", seconds=waited)
