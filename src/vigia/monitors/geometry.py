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


def distance_to_go(sample: Telemetry) -> float | None:
    """How far the robot still has to go: along its plan when it has one, else straight to the
    goal; ``None`` when it has neither (or the plan is empty or not finite)."""
    path = sample.path
    if path is not None and len(path) > 0 and np.isfinite(path).all():
        return distance_along(np.asarray(path, dtype=np.float64), sample.x, sample.y)
    if sample.goal is not None and all(math.isfinite(c) for c in sample.goal):
        return math.hypot(sample.goal[0] - sample.x, sample.goal[1] - sample.y)
    return None
