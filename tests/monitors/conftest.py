"""Telemetry builders for the monitor tests."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator

import numpy as np
import pytest

from vigia.monitors import Monitor, Symptom
from vigia.supervisor import Telemetry

#: A straight corridor plan along x, from 0 to 20 m.
CORRIDOR = np.array([[0.0, 0.0], [20.0, 0.0]])
GOAL = (20.0, 0.0)


def make_sample(t: float, x: float = 0.0, y: float = 0.0, theta: float = 0.0, *,
                v: float = 0.0, w: float = 0.0, v_cmd: float = 0.0, w_cmd: float = 0.0,
                path: np.ndarray | None = CORRIDOR,
                goal: tuple[float, float] | None = GOAL) -> Telemetry:
    return Telemetry(t, x, y, theta, v, w, v_cmd, w_cmd, path, goal)


def timeline(seconds: float, rate: float = 10.0, start: float = 0.0) -> Iterator[float]:
    """Sample times ``start, start + 1/rate, ...`` up to ``start + seconds`` (exact multiples)."""
    for k in range(round(seconds * rate) + 1):
        yield start + k / rate


@pytest.fixture
def sample() -> Callable[..., Telemetry]:
    return make_sample


@pytest.fixture
def times() -> Callable[..., Iterator[float]]:
    return timeline


@pytest.fixture
def corridor() -> np.ndarray:
    return CORRIDOR


def all_symptoms(monitor: Monitor, samples: Iterable[Telemetry]) -> list[Symptom]:
    return [s for s in map(monitor.check, samples) if s is not None]


def first_firing(monitor: Monitor, samples: Iterable[Telemetry]) -> float | None:
    fired = all_symptoms(monitor, samples)
    return fired[0].t if fired else None


@pytest.fixture
def symptoms() -> Callable[..., list[Symptom]]:
    """The symptoms a monitor reports over samples, in order."""
    return all_symptoms


@pytest.fixture
def fires_at() -> Callable[..., float | None]:
    """The time of a monitor's first firing over samples, or ``None``."""
    return first_firing

