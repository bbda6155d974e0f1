"""SD, spinning detected: the heading turns a lot while the robot stays in place."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from vigia.monitors.base import Monitor, Symptom, parameter
from vigia.monitors.geometry import wrap_angle

if TYPE_CHECKING:
    from vigia.core.telemetry import Telemetry


@dataclass(eq=False, kw_only=True)
class SpinMonitor(Monitor):
    """Fires while the heading has swept more than ``turn`` radians (one full turn, 2π) since
    the robot was last ``radius`` metres away from where it is (0.5 m, Nav2's progress radius).

    The sweep is the range (max minus min) of the unwrapped heading, so heading noise of a
    standing robot stays bounded instead of adding up, and a back-and-forth wiggle counts by
    its amplitude, not its number of swings. Nav2's spin recovery turns π/2 by default; a full
    turn in place is more than any nominal manoeuvre needs.
    """

    kind = "SD"
    default_component = "SD"

    turn: float = parameter(2 * math.pi)
    radius: float = parameter(0.5)

    def _reset(self) -> None:
        self._anchor: tuple[float, float, float] | None = None  # (t, x, y)
        self._heading = 0.0  # unwrapped
        self._last_theta = 0.0
        self._low = self._high = 0.0

    def _check(self, s: Telemetry) -> Symptom | None:
        self._heading += wrap_angle(s.theta - self._last_theta)
        self._last_theta = s.theta
        if self._anchor is None or math.hypot(s.x - self._anchor[1],
                                              s.y - self._anchor[2]) > self.radius:
            self._anchor = (s.t, s.x, s.y)
            self._low = self._high = self._heading
            return None
        self._low, self._high = min(self._low, self._heading), max(self._high, self._heading)
        swept = self._high - self._low
        if swept <= self.turn:
            return None
        moved = math.hypot(s.x - self._anchor[1], s.y - self._anchor[2])
        return self.symptom(
            s, f"heading swept {math.degrees(swept):.0f}° in {s.t - self._anchor[0]:.1f} s "
               f"within {moved:.2f} m (limit {math.degrees(self.turn):.0f}° within "
               f"{self.radius:g} m)",
            swept=swept, moved=moved, seconds=s.t - self._anchor[0])
