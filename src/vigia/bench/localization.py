"""The robot's belief about where it is: odometry, corrected by map matching while it tracks.

Odometry integrates the true motion with noise (and, in a ``lost`` scenario, a heading drift per
metre). While the estimate is within ``capture`` metres and ``capture_heading`` radians of the
truth, map matching pulls it back at ``tracking_gain`` per second, as AMCL keeps a tracked robot
localized; once outside, it has lost track and stays lost (the kidnapped-robot problem AMCL does
not solve) until Relocalize puts it back.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vigia.monitors import geometry
from vigia.monitors.geometry import wrap_angle


@dataclass(frozen=True)
class LocalizationSpec:
    """Noise and tracking of the localization; the defaults keep a nominal robot localized."""

    #: Standard deviation of the odometry's translation error, a fraction of the distance.
    odometry_noise: float = 0.02
    #: Standard deviation of its heading error, a fraction of the angle turned.
    turn_noise: float = 0.02
    #: A systematic heading error per metre travelled (a slipping wheel, a biased gyro).
    heading_drift: float = 0.0
    #: Map matching's pull towards the truth, per second, while tracking.
    tracking_gain: float = 0.5
    capture: float = 0.5
    capture_heading: float = 0.5
    #: Relocalization's residual error: standard deviations in metres and radians.
    relocalize_noise: tuple[float, float] = (0.05, 0.02)


def relative_motion(before: np.ndarray, after: np.ndarray) -> np.ndarray:
    """The motion ``(dx, dy, dtheta)`` from pose ``before`` to ``after``, in ``before``'s frame."""
    c, s = math.cos(before[2]), math.sin(before[2])
    dx, dy = after[0] - before[0], after[1] - before[1]
    return np.array([c * dx + s * dy, -s * dx + c * dy, wrap_angle(after[2] - before[2])])


def compose(pose: np.ndarray, motion: np.ndarray) -> np.ndarray:
    """``pose`` moved by ``motion`` given in its own frame, heading wrapped."""
    x, y, theta = geometry.compose(pose, motion)
    return np.array([x, y, wrap_angle(theta)])


class Localizer:
    """The pose estimate of one run; every random draw from the run's Generator."""

    def __init__(self, spec: LocalizationSpec, start: np.ndarray, rng: np.random.Generator):
        self.spec, self.rng = spec, rng
        self.estimate = np.asarray(start, dtype=np.float64).copy()
        self.tracking = True

    def error(self, truth: np.ndarray) -> tuple[float, float]:
        """Position and heading error of the estimate against ``truth``."""
        return (math.hypot(*(self.estimate[:2] - truth[:2])),
                abs(wrap_angle(self.estimate[2] - truth[2])))

    def update(self, before: np.ndarray, after: np.ndarray, dt: float) -> None:
        """Fold in one step of true motion from ``before`` to ``after`` taking ``dt`` seconds."""
        spec = self.spec
        motion = relative_motion(before, after)
        distance = math.hypot(motion[0], motion[1])
        noisy = motion * np.array([1.0 + self.rng.normal(0.0, spec.odometry_noise),
                                   1.0 + self.rng.normal(0.0, spec.odometry_noise), 1.0])
        noisy[2] += self.rng.normal(0.0, spec.turn_noise) * abs(motion[2])
        noisy[2] += spec.heading_drift * distance
        self.estimate = compose(self.estimate, noisy)
        position_error, heading_error = self.error(after)
        if position_error > spec.capture or heading_error > spec.capture_heading:
            self.tracking = False
        if self.tracking:
            pull = min(1.0, spec.tracking_gain * dt)
            self.estimate[:2] += pull * (after[:2] - self.estimate[:2])
            self.estimate[2] = wrap_angle(self.estimate[2] + pull * wrap_angle(
                after[2] - self.estimate[2]))

    def relocalize(self, truth: np.ndarray) -> None:
        """Put the estimate back near ``truth`` (within the relocalization noise); track again."""
        sigma_xy, sigma_theta = self.spec.relocalize_noise
        self.estimate = np.array([truth[0] + self.rng.normal(0.0, sigma_xy),
                                  truth[1] + self.rng.normal(0.0, sigma_xy),
                                  wrap_angle(truth[2] + self.rng.normal(0.0, sigma_theta))])
        self.tracking = True

    def displace(self, offset: np.ndarray) -> None:
        """Shift the estimate by ``(dx, dy, dtheta)`` in the map frame (a localization fault)."""
        self.estimate = self.estimate + np.asarray(offset, dtype=np.float64)
        self.estimate[2] = wrap_angle(self.estimate[2])
