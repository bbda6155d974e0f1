"""The watchdog: the robot takes much longer than its path should take."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from vigia.monitors.base import TIME_RESOLUTION, Monitor, Symptom, parameter
from vigia.monitors.geometry import distance_to_go

if TYPE_CHECKING:
    from vigia.core.telemetry import Telemetry


@dataclass(eq=False, kw_only=True)
class Watchdog(Monitor):
    """Fires while a stretch of navigation has lasted more than ``factor`` times what its
    distance to go at the start should take at ``nominal_speed``, plus ``slack`` seconds.

    A stretch starts at the first sample with a distance to go (along the plan, or straight to
    the goal) after a reset (every FP resumption) or a change of goal. ``nominal_speed`` is
    0.26 m/s, the ``max_vel_x`` of the controller in Nav2's example parameters; ``factor`` 3
    and ``slack`` 10 s are vigia's: "much longer" with room for turns and slow-downs. The paper
    names the watchdog timer among its monitors but gives it no observation in Table 3; vigia
    reports it as EPS by default (the task-scale form of "should progress but has not"), which a
    config can change with ``component``.
    """

    kind = "watchdog"
    default_component = "EPS"
    fields = ("t", "x", "y")

    nominal_speed: float = parameter(0.26)
    factor: float = parameter(3.0)
    slack: float = parameter(10.0)

    def _reset(self) -> None:
        self._goal: tuple[float, float] | None = None
        self._start: tuple[float, float] | None = None  # (t, distance to go)

    def _check(self, s: Telemetry) -> Symptom | None:
        if s.goal != self._goal:
            self._goal, self._start = s.goal, None
        if self._start is None:
            to_go = distance_to_go(s)
            if to_go is not None:
                self._start = (s.t, to_go)
            return None
        t0, to_go0 = self._start
        allowed = self.factor * to_go0 / self.nominal_speed + self.slack
        elapsed = s.t - t0
        if elapsed <= allowed + TIME_RESOLUTION:
            return None
        return self.symptom(
            s, f"{elapsed:.1f} s on a stretch of {to_go0:.2f} m that should take "
               f"{to_go0 / self.nominal_speed:.1f} s at {self.nominal_speed:g} m/s "
               f"(limit {allowed:.1f} s)",
            elapsed=elapsed, allowed=allowed, distance=to_go0)
