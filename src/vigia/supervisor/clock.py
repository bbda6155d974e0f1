"""The supervisor's time: an injected clock, simulated in tests, benches and replays."""

from __future__ import annotations

import time
from typing import Protocol


class Clock(Protocol):
    """Where the supervisor reads the time and waits for its next tick."""

    def now(self) -> float:
        """The current time in seconds (the same clock as the telemetry's ``t``)."""
        ...

    def sleep_until(self, t: float) -> None:
        """Return once :meth:`now` has reached ``t`` (at once if it already has)."""
        ...


class SimulatedClock:
    """A clock that jumps forward when waited on: a run takes no wall time.

    An adapter over a simulator shares it and brings its world up to :meth:`now` when polled.
    """

    def __init__(self, start: float = 0.0) -> None:
        self._now = float(start)

    def now(self) -> float:
        return self._now

    def sleep_until(self, t: float) -> None:
        self._now = max(self._now, float(t))


class WallClock:
    """The machine's monotonic clock, for a live robot."""

    def now(self) -> float:
        return time.monotonic()

    def sleep_until(self, t: float) -> None:
        delay = t - time.monotonic()
        if delay > 0:
            time.sleep(delay)
