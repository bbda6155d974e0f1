"""Supervising a recorded run offline: the monitors and the decisor over a bag's telemetry.

The robot in the bag did what it did; the supervisor's actions are recommendations, recorded
by the replay adapter. When the bag was recorded by vigia (:class:`~vigia.ros.BagRecorder`), the
outcomes its actions reported are replayed too, and the run's settings and monitors are used, so
the replay repeats the run's symptoms and decisions. In a foreign bag nothing says what a
recommended recovery would have found: its step lasts one FP period, observes nothing, and its
telemetry goes unmonitored (Table 4 of the paper: monitors run only during FP).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

from vigia.decision import Decisor
from vigia.model import POMDP
from vigia.monitors import Monitor, build_monitors, load_monitors
from vigia.monitors.base import TIME_RESOLUTION
from vigia.ros.bag import BagError, Recording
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


def recorded_setup(recording: Recording) -> tuple[SupervisorConfig, list[Monitor]]:
    """The supervisor settings and monitors of the run that vigia recorded in ``recording``
    (its ``/vigia/run`` header), or vigia's defaults for a bag vigia did not record."""
    if recording.run is None:
        return SupervisorConfig(), load_monitors()
    run, source = recording.run, f"{recording.path}:/vigia/run"
    try:
        supervisor = {**run["config"], "decisor": run["decisor"]}
        monitors = {m["name"]: {k: v for k, v in m.items() if k != "name"}
                    for m in run["monitors"]}
    except (KeyError, TypeError, AttributeError) as error:
        raise BagError(f"{source}: not the run header vigia records ({type(error).__name__}: "
                       f"{error}); replay the bag with --config to set up the run") from None
    config = SupervisorConfig.from_table({"supervisor": supervisor}, source)
    return config, build_monitors({"monitors": monitors}, source)


def replay(recording: Recording, model: POMDP, *, config: SupervisorConfig | None = None,
           monitors: Sequence[Monitor] | None = None, decisor: Decisor | None = None,
           sinks: Iterable[Sink] = ()) -> tuple[RunResult, FakeAdapter]:
    """Run the supervisor over ``recording``; the result, and the adapter whose ``commands``
    are the recommended actions with their times. ``config`` and ``monitors`` default to the
    recorded run's (:func:`recorded_setup`)."""
    if config is None or monitors is None:
        recorded_config, recorded_monitors = recorded_setup(recording)
        config = config or recorded_config
        monitors = recorded_monitors if monitors is None else monitors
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
