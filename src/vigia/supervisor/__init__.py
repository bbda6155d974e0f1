"""The supervisor: the one loop from telemetry to symptoms, belief, decision and action.

:func:`vigia.supervisor.step.step` is the one supervision step (belief update, the decisor's
observe, decide) that every loop runs; :class:`Adapter` is the boundary to a navigation stack;
:class:`Telemetry` and :class:`ActionOutcome` are what crosses it; :class:`Clock` the injected
time; :class:`Sink` the consumers of each :class:`StepRecord`; :class:`Supervisor` runs the loop
and :class:`FakeAdapter` is a scripted robot for tests.
"""

from vigia.core.telemetry import ActionOutcome, Telemetry, path_length
from vigia.supervisor.adapter import Adapter, AdapterError
from vigia.supervisor.clock import Clock, SimulatedClock, WallClock
from vigia.supervisor.config import DEFAULT_TIMEOUTS, SupervisorConfig
from vigia.supervisor.fake import FakeAdapter
from vigia.supervisor.loop import FOLLOW_PATH, RunResult, StopReason, Supervisor
from vigia.supervisor.step import StepResult
from vigia.supervisor.trace import JsonlTrace, Sink, StepRecord, read_trace

__all__ = [
    "DEFAULT_TIMEOUTS",
    "FOLLOW_PATH",
    "ActionOutcome",
    "Adapter",
    "AdapterError",
    "Clock",
    "FakeAdapter",
    "JsonlTrace",
    "RunResult",
    "SimulatedClock",
    "Sink",
    "StepRecord",
    "StepResult",
    "StopReason",
    "Supervisor",
    "SupervisorConfig",
    "Telemetry",
    "WallClock",
    "path_length",
    "read_trace",
]
