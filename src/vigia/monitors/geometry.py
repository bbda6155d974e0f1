"""Plane geometry the monitors share: distances, headings, progress along a path."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from vigia.core.telemetry import Telemetry


def compose(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float]:
    """The planar pose ``b`` (given in ``a``'s frame) in ``a``'s parent frame; heading unwrapped."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return (a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], a[2] + b[2])


#: The clearance a robot keeps beyond its radius, m (the bench's controller and the live node).
MARGIN = 0.05
#: The headings a robot weighs for room, in its own frame.
HEADINGS = np.radians(np.arange(-90.0, 90.1, 5.0))


def free_distance(points: np.ndarray, headings: np.ndarray, half_width: float,
                  horizon: float) -> np.ndarray:
    """For each heading, how far a body ``2 * half_width`` wide can drive before a hit point
    (scan points ``(N, 2)`` in the robot frame).

    A point beside the robot (less than ``half_width`` ahead) blocks only if it is in the body's
    own width (``half_width - MARGIN``): a robot pressed close to a wall can still drive along
    it or away from it.
    """
    if len(points) == 0:
        return np.full(len(headings), horizon)
    ux, uy = np.cos(headings)[:, None], np.sin(headings)[:, None]
    along = points[:, 0] * ux + points[:, 1] * uy
    lateral = np.abs(points[:, 1] * ux - points[:, 0] * uy)
    blocking = (along > 0) & ((lateral < half_width - MARGIN)
                              | ((lateral < half_width) & (along > half_width)))
    reach = along - np.sqrt(np.clip(half_width**2 - lateral**2, 0.0, None))
    return np.clip(np.where(blocking, reach, horizon).min(axis=1), 0.0, horizon)


def freer_side(points: np.ndarray, half_width: float, horizon: float) -> float:
    """+1 when there is more room to the left (the mean free distance over the headings), -1
    when to the right: where Move Away turns."""
    room = free_distance(points, HEADINGS, half_width, horizon)
    return math.copysign(1.0, room[HEADINGS > 0].mean() - room[HEADINGS < 0].mean())


def wrap_angle(angle: float) -> float:
    """``angle`` in ``[-pi, pi)``."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


def distance_along(path: np.ndarray, x: float, y: float) -> float:
    """The distance left to the end of ``path`` ``(N, 2)`` from the point of it nearest to
    ``(x, y)``, following the path."""
    if len(path) == 1:
        return math.hypot(path[0, 0] - x, path[0, 1] - y)
    a, b = path[:-1], path[1:]
    seg = b - a
    seg_len = np.hypot(seg[:, 0], seg[:, 1])
    denom = np.where(seg_len > 0, seg_len**2, 1.0)
    u = np.clip(((x - a[:, 0]) * seg[:, 0] + (y - a[:, 1]) * seg[:, 1]) / denom, 0.0, 1.0)
    near = a + u[:, None] * seg
    i = int(np.argmin(np.hypot(near[:, 0] - x, near[:, 1] - y)))
    return float((1.0 - u[i]) * seg_len[i] + seg_len[i + 1:].sum())


def point_ahead(path: np.ndarray | None, pose: Sequence[float], distance: float
                ) -> tuple[float, float]:
    """The point ``distance`` metres ahead on ``path`` from its point nearest to ``pose`` (the
    end of the path if it is shorter); straight ahead of the heading without a path."""
    if path is None or len(path) < 2:
        return (pose[0] + distance * math.cos(pose[2]), pose[1] + distance * math.sin(pose[2]))
    near = int(np.argmin(np.hypot(path[:, 0] - pose[0], path[:, 1] - pose[1])))
    steps = np.hypot(*np.diff(path[near:], axis=0).T)
    along = np.concatenate(([0.0], np.cumsum(steps)))
    i = int(np.searchsorted(along, distance))
    if i >= len(along):
        return float(path[-1, 0]), float(path[-1, 1])
    return float(path[near + i, 0]), float(path[near + i, 1])


def distance_to_go(sample: Telemetry) -> float | None:
    """How far the robot still has to go: along its plan when it has one, else straight to the
    goal; ``None`` when it has neither (or the plan is empty or not finite)."""
    path = sample.path
    if path is not None and len(path) > 0 and np.isfinite(path).all():
        return distance_along(np.asarray(path, dtype=np.float64), sample.x, sample.y)
    if sample.goal is not None and all(math.isfinite(c) for c in sample.goal):
        return math.hypot(sample.goal[0] - sample.x, sample.goal[1] - sample.y)
    return None
