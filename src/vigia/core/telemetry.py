"""What the supervisor knows of the robot: telemetry samples in, action outcomes back.

Both are plain values that any navigation stack can produce: a bench adapter, a ROS bag, a live
robot. Times are seconds on the robot's clock; poses are in the map frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

#: The numeric fields of a sample, the ones a NaN can spoil.
NUMERIC_FIELDS = ("t", "x", "y", "theta", "v", "w", "v_cmd", "w_cmd")


@dataclass(frozen=True, eq=False)
class Telemetry:
    """One telemetry sample.

    ``x, y, theta`` is the robot's *estimated* pose (what its localization believes, which can
    drift from the truth); ``v, w`` its measured forward and turning speed; ``v_cmd, w_cmd`` what
    the navigation stack commands. A value that the source does not know is ``nan`` (the
    monitors that need it then ignore the sample and count it). ``path`` is the current plan as an
    ``(N, 2)`` array of map points from the robot towards the goal, ``goal`` the task's goal;
    either is ``None`` while there is none (or it is not known); an empty plan (no points) says
    the stack's planner found no path to the goal.
    """

    t: float
    x: float
    y: float
    theta: float
    v: float
    w: float
    v_cmd: float
    w_cmd: float
    path: np.ndarray | None = None
    goal: tuple[float, float] | None = None

    def is_finite(self, names: tuple[str, ...] = NUMERIC_FIELDS) -> bool:
        """Whether the fields ``names`` are all finite numbers."""
        return all(math.isfinite(getattr(self, n)) for n in names)

    def summary(self) -> dict[str, object]:
        """The sample as the step trace shows it (the path as its length and point count)."""
        out: dict[str, object] = {n: _rounded(getattr(self, n)) for n in NUMERIC_FIELDS}
        if self.path is not None:
            out["path_points"] = len(self.path)
            out["path_length"] = _rounded(path_length(self.path))
        if self.goal is not None:
            out["goal"] = [_rounded(self.goal[0]), _rounded(self.goal[1])]
        return out


def path_length(path: np.ndarray) -> float:
    """The length of a polyline ``(N, 2)``, 0 for fewer than two points."""
    if len(path) < 2:
        return 0.0
    return float(np.hypot(*np.diff(path, axis=0).T).sum())


def _rounded(value: float) -> float | None:
    """A number for JSON: 4 decimals, ``None`` for nan or infinity (JSON has no nan)."""
    return round(float(value), 4) if math.isfinite(value) else None


@dataclass(frozen=True)
class ActionOutcome:
    """What an action reports when it completes.

    ``components`` are the observation components it observed (Table 4 of the paper): ``{"BO"}``
    after a GO that got through the blockage, ``{"ALT"}`` after an NP that found a route, empty
    when it found nothing or the action reports nothing (RL, MA, SH, GU). ``note`` is free text
    for the trace ("backed off 0.6 m", "no route around the blockage").
    """

    components: frozenset[str] = field(default_factory=frozenset)
    note: str = ""


@dataclass(frozen=True)
class StackReport:
    """What a navigation stack says of itself, for navigators that read it rather than vigia's
    monitors (Nav2's behavior tree reads its actions' error codes): the index of the task it is
    on, and its typed failures since the last report as ``(server, code)``: ``server`` is
    ``planner`` or ``controller``, ``code`` Nav2's error name (``NO_VALID_PATH``,
    ``FAILED_TO_MAKE_PROGRESS``, ...)."""

    task: int
    failures: tuple[tuple[str, str], ...] = ()


class ReportsStack(Protocol):
    """An adapter whose stack reports itself (the bench's does; a Nav2 adapter would, from its
    actions' results)."""

    def stack_report(self) -> StackReport:
        """The stack's report since the last call."""
        ...


__all__ = ["NUMERIC_FIELDS", "ActionOutcome", "ReportsStack", "StackReport", "Telemetry",
           "path_length"]
