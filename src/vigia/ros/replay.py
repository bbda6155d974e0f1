"""Supervising a recorded run offline: the monitors and the decisor over a bag's telemetry.

The robot in the bag did what it did; the supervisor's actions are recommendations, recorded
by the replay adapter. When the bag was recorded by vigia (:class:`~vigia.ros.BagRecorder`), the
outcomes its actions reported are replayed too, so the replay repeats the run's symptoms and
decisions. In a foreign bag nothing says what a recommended recovery would have found: its step
lasts one FP period, observes nothing, and its telemetry goes unmonitored (Table 4 of the paper:
monitors run only during FP).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

from vigia.decision import Decisor
from vigia.model import POMDP
from vigia.monitors import Monitor
from vigia.monitors.base import TIME_RESOLUTION
from vigia.ros.bag import Recording
from vigia.supervisor import (
    ActionOutcome,
    FakeAdapter,
    RunResult,
    SimulatedClock,
    Sink,
    Supervisor,
    SupervisorConfig,
)


class RecordedOutcomes:
    """The outcome script of a replay: a recorded step's outcome when the replay starts the same
    action at the same time, else "recommended only" after one FP period."""

    def __init__(self, steps: Sequence[dict[str, Any]], config: SupervisorConfig) -> None:
        self.config = config
        self._steps = {(s["action"], round(s["t_start"] / config.tick)): s for s in steps}

    def __call__(self, action: str, started: float, now: float) -> ActionOutcome | None:
        recorded = self._steps.get((action, round(started / self.config.tick)))
        if recorded is None:
            if now - started >= self.config.fp_step - TIME_RESOLUTION:
                return ActionOutcome(note="recommended only: the recording cannot tell what "
                                          f"{action} would have found")
            return None
        if recorded["ended_by"] == "outcome" and now >= recorded["t_end"] - TIME_RESOLUTION:
            return ActionOutcome(frozenset(recorded["outcome"]), recorded["outcome_note"])
        return None  # it timed out, or the run ended: the supervisor ends the step itself


def replay(recording: Recording, model: POMDP, *, config: SupervisorConfig | None = None,
           monitors: Sequence[Monitor] | None = None, decisor: Decisor | None = None,
           sinks: Iterable[Sink] = ()) -> tuple[RunResult, FakeAdapter]:
    """Run the supervisor over ``recording``; the result, and the adapter whose ``commands``
    are the recommended actions with their times."""
    config = config or SupervisorConfig()
    run, end = recording.run or {}, recording.end or {}
    start = float(run.get("t_start", recording.samples[0].t))
    until = float(end.get("t_end", max(s.t for s in recording.samples)))
    clock = SimulatedClock(start)
    adapter = FakeAdapter(clock, recording.samples, outcomes=RecordedOutcomes(recording.steps,
                                                                              config),
                          until=until)
    supervisor = Supervisor(model, adapter, clock=clock, config=config, monitors=monitors,
                            decisor=decisor, sinks=sinks)
    return supervisor.run(), adapter
