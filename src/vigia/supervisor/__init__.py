"""The supervisor: the one loop from telemetry to symptoms, belief, decision and action.

:class:`Adapter` is the boundary to a navigation stack; :class:`Telemetry` and
:class:`ActionOutcome` are what crosses it; :class:`Clock` the injected time; :class:`Sink` the
consumers of each :class:`StepRecord`.
"""

from vigia.supervisor.adapter import Adapter, AdapterError
from vigia.supervisor.clock import Clock, SimulatedClock, WallClock
from vigia.supervisor.telemetry import ActionOutcome, Telemetry, path_length
from vigia.supervisor.trace import JsonlTrace, Sink, StepRecord, read_trace

__all__ = [
    "ActionOutcome",
    "Adapter",
    "AdapterError",
    "Clock",
    "JsonlTrace",
    "SimulatedClock",
    "Sink",
    "StepRecord",
    "Telemetry",
    "WallClock",
    "path_length",
    "read_trace",
]
