"""What every monitor shares: the symptom it reports and how it treats bad telemetry.

A monitor watches telemetry for one *symptom*, a significant difference between what the robot
does and what the nominal situation would show (section 2 of the paper). The supervisor runs the
monitors only while the robot follows its path (FP), and resets them when FP resumes after a
recovery action, so each monitor's windows cover one stretch of navigation.

Bad telemetry never makes a monitor fire and never crashes it. :meth:`Monitor.check` drops, and
counts in :attr:`Monitor.ignored`, a sample with a non-finite number in a field the monitor
reads (``nan``), one with the same time as the last accepted one (``duplicate``) and one older
than it (``out_of_order``). A sample more than ``max_gap`` seconds after the last accepted one is
kept but restarts the monitor's windows, counted as ``gap``: a monitor never reasons across a hole
in the data.
"""

from __future__ import annotations

import dataclasses
import math
from abc import ABC, abstractmethod
from collections import Counter
from dataclasses import dataclass, field
from typing import Any, ClassVar

from vigia.core.config import in_range
from vigia.core.symptoms import Symptom
from vigia.core.telemetry import Telemetry

#: Times closer than this (seconds) are the same time: a bag stores nanoseconds, and sums of
#: float ticks drift by far less, so a recorded run replays on the same ticks.
TIME_RESOLUTION = 1e-6
#: Telemetry more than this many seconds apart is a hole in the data (10 missed samples at 10 Hz).
DEFAULT_MAX_GAP = 1.0


def parameter(default: float, low: float = 0.0, high: float = math.inf) -> Any:
    """A monitor parameter: a number strictly between ``low`` and ``high``, checked when the
    monitor is made."""
    return field(default=default, metadata={"low": low, "high": high})


@dataclass(eq=False, kw_only=True)
class Monitor(ABC):
    """A symptom detector; subclasses are dataclasses (``kw_only=True, eq=False``) whose
    :func:`parameter` fields are their settings, and implement :meth:`_reset` and :meth:`_check`.

    ``name`` defaults to the kind, ``component`` to the kind's observation component.
    """

    #: The name a config uses for this kind of monitor.
    kind: ClassVar[str]
    #: The observation component (Table 3 of the paper) its firing reports, unless configured.
    default_component: ClassVar[str]
    #: The telemetry fields it reads; a sample with a non-finite one is ignored.
    fields: ClassVar[tuple[str, ...]] = ("t", "x", "y", "theta")

    name: str = ""
    component: str = ""
    #: Seconds between samples beyond which the data has a hole.
    max_gap: float = parameter(DEFAULT_MAX_GAP)

    def __post_init__(self) -> None:
        self.name = self.name or self.kind
        self.component = self.component or self.default_component
        for f in dataclasses.fields(self):
            if "low" in f.metadata:
                setattr(self, f.name, in_range(f.name, getattr(self, f.name), f.metadata["low"],
                                               f.metadata["high"]))
        #: Samples ignored, by why (``nan``, ``duplicate``, ``out_of_order``, ``gap``).
        self.ignored: Counter[str] = Counter()
        #: How many samples it has judged (those not ignored).
        self.accepted = 0
        self.reset()

    @classmethod
    def parameters(cls) -> list[str]:
        """What a config may set for this kind: its own parameters, then the shared ones."""
        shared = [f.name for f in dataclasses.fields(Monitor)]
        own = [f.name for f in dataclasses.fields(cls) if f.name not in shared]
        return own + [name for name in shared if name != "name"]

    def reset(self) -> None:
        """Forget the past: called at the start of a run and whenever FP resumes."""
        self._last_t: float | None = None
        self._reset()

    def settings(self) -> dict[str, object]:
        """The monitor's parameters, as a config would set them."""
        return {name: getattr(self, name) for name in self.parameters()}

    def check(self, sample: Telemetry) -> Symptom | None:
        """Read one sample; the symptom if the monitored condition holds now, else ``None``."""
        if not sample.is_finite(self.fields):
            self.ignored["nan"] += 1
            return None
        if self._last_t is not None:
            if abs(sample.t - self._last_t) <= TIME_RESOLUTION:
                self.ignored["duplicate"] += 1
                return None
            if sample.t < self._last_t:
                self.ignored["out_of_order"] += 1
                return None
            if sample.t - self._last_t > self.max_gap + TIME_RESOLUTION:
                self.ignored["gap"] += 1
                self._reset()
        self._last_t = sample.t
        self.accepted += 1
        return self._check(sample)

    def symptom(self, sample: Telemetry, why: str, **numbers: float) -> Symptom:
        return Symptom(self.name, self.component, sample.t, why,
                       {k: float(v) for k, v in numbers.items()})

    @abstractmethod
    def _reset(self) -> None:
        """Clear the monitor's windows."""

    @abstractmethod
    def _check(self, sample: Telemetry) -> Symptom | None:
        """Judge one good sample, later than every one before it since the last reset."""


__all__ = ["DEFAULT_MAX_GAP", "TIME_RESOLUTION", "Monitor", "Symptom", "in_range", "parameter"]
