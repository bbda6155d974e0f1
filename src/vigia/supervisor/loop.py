"""The supervisor: the one loop of vigia, at a fixed tick from an injected clock.

Every tick it polls the adapter's telemetry and runs on it the monitors that the running action
can observe (the model's ``O`` says which components an action can produce: on the robot model,
the monitors' during Follow Path only, Table 4 of the paper), or polls a recovery action's
outcome. The model's nominal action (its first: FP on the robot) is what the robot does while
nothing is wrong; its POMDP step ends after ``fp_step`` seconds. Any other action's step ends
when it reports its outcome or reaches its time limit. A monitor is reset when an action it
watches starts after one it did not. At the end of a step the fired monitors' components and
the outcome's components form the joint observation, and :func:`vigia.supervisor.step.step`
updates the belief (eq. 6 of the paper), lets the decisor observe and decide; every sink
receives the step's record and the adapter is told the action.

Failures are reported and handled, never hidden: a monitor that raises is disabled for the rest
of the run and named in the step's ``events``; a step whose monitors got no usable telemetry
(and nothing fired) keeps the predicted belief (no observation is not "no symptom"); an
observation the model calls impossible keeps the predicted belief; an adapter that raises stops
the run with :attr:`StopReason.ADAPTER_ERROR` and its message.
"""

from __future__ import annotations

import enum
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Any

from vigia.belief.engine import engine_for
from vigia.belief.factored import FactoredFilter
from vigia.core.symptoms import Symptom
from vigia.core.telemetry import ActionOutcome, Telemetry
from vigia.decision import Decision, Decisor, solved_decisor
from vigia.decision.factored import FACTORED_STRATEGIES, make_factored_decisor
from vigia.errors import ConfigError
from vigia.model import POMDP
from vigia.model.factored import FactoredModel
from vigia.monitors import Monitor, load_monitors
from vigia.supervisor.adapter import Adapter
from vigia.supervisor.clock import Clock
from vigia.supervisor.config import SupervisorConfig
from vigia.supervisor.step import step as supervision_step
from vigia.supervisor.trace import Sink, StepRecord

#: The robot model's nominal action, Follow Path (the bench and the bag replay name it; the loop
#: takes the nominal action from the model).
FOLLOW_PATH = "FP"


def recoveries(actions: Iterable[str]) -> list[str]:
    """The recovery actions of a run in order, a repeat of the last one left out (``GO FP GO NP``
    -> GO NP)."""
    out: list[str] = []
    for a in actions:
        if a != FOLLOW_PATH and (not out or out[-1] != a):
            out.append(a)
    return out


class StopReason(enum.Enum):
    """Why a run ended."""

    FINISHED = "finished"  # the adapter had nothing more to do
    TIME_LIMIT = "time_limit"  # the run reached the duration it was given
    ADAPTER_ERROR = "adapter_error"  # the adapter raised; see RunResult.message
    INTERRUPTED = "interrupted"  # KeyboardInterrupt
    ERROR = "error"  # the supervisor itself failed (a decisor or model bug); the error goes on


@dataclass(frozen=True, eq=False)
class RunResult:
    """What a run did: why it stopped, every step, the final belief."""

    reason: StopReason
    message: str
    steps: tuple[StepRecord, ...]
    #: The flat belief ``(S,)``, or a :class:`~vigia.belief.factored.FactoredBelief`.
    belief: Any
    t_start: float
    t_end: float
    #: Samples each monitor ignored, by kind (``nan``, ``duplicate``, ``out_of_order``, ``gap``).
    ignored: dict[str, dict[str, int]] = field(default_factory=dict)
    #: Sinks that raised and were dropped.
    sink_errors: tuple[str, ...] = ()

    @property
    def actions(self) -> list[str]:
        """The action of every step, in order."""
        return [s.action for s in self.steps]

    @property
    def duration(self) -> float:
        return self.t_end - self.t_start

    def summary(self) -> dict[str, object]:
        return {"reason": self.reason.value, "message": self.message, "steps": len(self.steps),
                "t_end": self.t_end, "duration": round(self.duration, 4),
                "actions": self.actions, "ignored": self.ignored,
                "sink_errors": list(self.sink_errors)}


class _AdapterFailed(Exception):
    """Internal: the adapter raised; carries the message to stop with."""


@dataclass
class _Step:
    """The step in progress."""

    index: int
    action: str
    #: The stack behavior run in place of ``action`` (see :attr:`Decision.command`), if any.
    command: str | None
    #: The tick at which an FP step's period ends, or a recovery action's time limit.
    last_tick: int
    t_start: float
    samples: list[Telemetry] = field(default_factory=list)
    symptoms: dict[str, Symptom] = field(default_factory=dict)  # first firing per monitor
    events: list[str] = field(default_factory=list)
    usable: bool = False  # some monitor accepted a sample


class Supervisor:
    """Runs ``model``'s belief and a decisor over an :class:`Adapter`.

    ``monitors`` default to vigia's default config, ``decisor`` to ``config.decisor`` built for
    ``model``; each monitor's component must be an observation component of ``model``.
    """

    def __init__(
        self,
        model: POMDP | FactoredModel,
        adapter: Adapter,
        *,
        clock: Clock,
        config: SupervisorConfig | None = None,
        monitors: Sequence[Monitor] | None = None,
        decisor: Decisor | None = None,
        sinks: Iterable[Sink] = (),
    ) -> None:
        self.model, self.adapter, self.clock = model, adapter, clock
        self.config = config or SupervisorConfig()
        self.monitors = list(load_monitors() if monitors is None else monitors)
        #: The belief engine: flat for a compiled model, factored (exact or Boyen-Koller
        #: projected, see docs/factored.md) for a :class:`FactoredModel`.
        self.updater = engine_for(model)
        if decisor is None and isinstance(self.updater, FactoredFilter):
            if self.config.threshold is not None:
                raise ConfigError(f"{model.source}: a factored belief has no dual-mode "
                                  f"decisors; choose one of {', '.join(FACTORED_STRATEGIES)}")
            decisor = make_factored_decisor(self.config.decisor, self.updater)
        self.decisor = decisor or solved_decisor(self.config.decisor, model,  # type: ignore[arg-type]
                                                 threshold=self.config.threshold)
        self.sinks = list(sinks)
        #: Sinks that raised during the current run, reported in the events and the summary.
        self.sink_errors: list[str] = []
        #: The nominal action: the model's first (Table 2 of the paper lists FP first).
        self.nominal = model.actions[0]
        #: Per action, the observation components it can produce (from ``O``).
        self._observed = [self.updater.observed_by(a) for a in range(len(model.actions))]
        observable = self.updater.observable()
        for m in self.monitors:
            if m.component not in observable:
                raise ConfigError(f"monitor {m.name} reports {m.component!r}, which is no "
                                  f"observation component of {model.source} (it has "
                                  f"{', '.join(sorted(observable))}): set its component")

    def warm_up(self) -> None:
        """Do once, and forget, what the steps will do: a belief update and a prediction (a step
        without usable telemetry) for each action, and a decision. Compiled kernels (numba) take
        seconds on a cold cache and hold the interpreter meanwhile; a live robot that waits for
        a decision must not wait for them. Call it before connecting."""
        belief = self.updater.start()
        for action in range(len(self.model.actions)):
            self.updater.update_or_predict(belief, action, self.updater.observation(()))
            self.updater.predict(belief, action)
        self.decisor.decide(belief)
        self.decisor.reset()

    # -- the run ---------------------------------------------------------------------------

    def run(self, *, seed: int | None = None, duration: float | None = None) -> RunResult:
        """Supervise until the adapter has finished, ``duration`` seconds have passed, or the
        adapter fails; every sink gets the header, each step and the summary."""
        cfg = self.config
        steps: list[StepRecord] = []
        belief = self.updater.start()
        active = list(self.monitors)
        reason, message = StopReason.ERROR, ""
        t0 = self.clock.now()
        t_now = t0
        self.sink_errors, self._reported_sink_errors = [], 0
        try:
            self._adapter("reset", seed)
            for m in active:
                m.ignored.clear()
                m.reset()
            self.decisor.reset()
            decision = self.decisor.decide(belief)
            self._emit("begin", self._header(seed, t0, belief, decision))
            step = self._start(0, decision, 0, t0, previous=None, active=active)
            tick = 0
            while True:
                tick += 1
                self.clock.sleep_until(t0 + tick * cfg.tick)
                t_now = self.clock.now()
                finished = self._adapter("finished")
                new = list(self._adapter("telemetry"))
                step.samples.extend(new)
                ended_by, outcome = self._advance(step, tick, new, active, finished)
                if duration is not None and t_now - t0 >= duration and ended_by is None:
                    ended_by, outcome = "time_limit", ActionOutcome()
                if ended_by is None:
                    continue
                belief, decision, record = self._close(step, t_now, ended_by, outcome, belief)
                steps.append(record)
                self._emit("step", record)
                if finished:
                    reason, message = StopReason.FINISHED, "the adapter has finished"
                    break
                if ended_by == "time_limit":
                    reason, message = StopReason.TIME_LIMIT, f"ran for {duration:g} s"
                    break
                step = self._start(step.index + 1, decision, tick, t_now,
                                   previous=step.action, active=active)
        except _AdapterFailed as failure:
            reason, message = StopReason.ADAPTER_ERROR, str(failure)
        except KeyboardInterrupt:
            reason, message = StopReason.INTERRUPTED, "interrupted"
            raise
        except Exception as error:
            message = f"the supervisor failed: {_describe(error)}"
            raise
        finally:
            if reason is not StopReason.ADAPTER_ERROR:
                try:
                    self.adapter.stop()
                except Exception as error:  # the run is over; say so and go on
                    message += f"; stopping the adapter raised {_describe(error)}"
            result = RunResult(reason, message, tuple(steps), belief, t0, t_now,
                               {m.name: dict(m.ignored) for m in self.monitors if m.ignored},
                               tuple(self.sink_errors))
            self._emit("end", result.summary())
        return result

    # -- one step --------------------------------------------------------------------------

    def _watching(self, action: str) -> frozenset[str]:
        """The observation components whose monitors run during ``action``."""
        return self._observed[self.model.actions.index(action)]

    def _start(self, index: int, decision: Decision, tick: int, t: float, *,
               previous: str | None, active: list[Monitor]) -> _Step:
        action = self.model.actions[decision.action]
        command = decision.command if action != self.nominal else None
        run = command or action
        limit = self.config.fp_step if action == self.nominal else self.config.timeout(run)
        step = _Step(index, action, command, tick + self.config.ticks(limit), t)
        if previous is not None:  # a run's start resets every monitor
            now, before = self._watching(action), self._watching(previous)
            for m in active:
                if m.component in now and m.component not in before:
                    m.reset()
        self._adapter("start", run)
        return step

    def _advance(self, step: _Step, tick: int, new: list[Telemetry], active: list[Monitor],
                 finished: bool) -> tuple[str | None, ActionOutcome]:
        """Run this tick's work for ``step``; how the step ended (``None`` while it runs)."""
        self._monitor(step, new, active)
        if step.action == self.nominal:
            if finished:
                return "finished", ActionOutcome()
            return ("period" if tick >= step.last_tick else None), ActionOutcome()
        outcome = self._adapter("poll_outcome")
        if outcome is not None:
            return "outcome", outcome
        if finished:
            return "finished", ActionOutcome()
        if tick >= step.last_tick:
            self._adapter("stop")
            return "timeout", ActionOutcome(
                note=f"no outcome in {self.config.timeout(step.command or step.action):g} s")
        return None, ActionOutcome()

    def _monitor(self, step: _Step, new: list[Telemetry], active: list[Monitor]) -> None:
        """Give the ``new`` samples to the monitors of ``active`` that ``step``'s action lets
        run; one that raises leaves ``active`` for the rest of the run."""
        watching = self._watching(step.action)
        for m in [m for m in active if m.component in watching]:
            for sample in new:
                before = m.accepted
                try:
                    symptom = m.check(sample)
                except Exception as error:  # a broken monitor must not stop the robot
                    active.remove(m)
                    step.events.append(f"monitor {m.name} raised {_describe(error)}; disabled "
                                       "for the rest of the run")
                    break
                step.usable |= m.accepted > before
                if symptom is not None and m.name not in step.symptoms:
                    step.symptoms[m.name] = symptom

    def _close(self, step: _Step, t: float, ended_by: str, outcome: ActionOutcome,
               belief: Any) -> tuple[Any, Decision, StepRecord]:
        model, events = self.model, step.events
        events.extend(self.sink_errors[self._reported_sink_errors:])
        self._reported_sink_errors = len(self.sink_errors)
        fired = {s.component for s in step.symptoms.values()} | set(outcome.components)
        a = model.actions.index(step.action)
        monitored = any(m.component in self._watching(step.action) for m in self.monitors)
        if monitored and not step.usable and not fired:
            events.append("no usable telemetry in this step: the belief is only predicted")
            z = None
        else:
            z = self.updater.observation(fired)
        done = supervision_step(self.updater, self.decisor, belief, a, z)
        if done.impossible is not None:
            events.append(f"{done.impossible}; keeping the predicted belief")
        belief, decision = done.belief, done.decision
        observation = "unobserved" if z is None else self.updater.observation_name(z)
        record = StepRecord(
            index=step.index, t_start=step.t_start, t_end=t, action=step.action,
            command=step.command, ended_by=ended_by, outcome=frozenset(outcome.components),
            outcome_note=outcome.note, symptoms=tuple(step.symptoms.values()),
            observation=observation, top_states=self._top(belief),
            marginals=self.updater.marginals(belief),
            next_action=model.actions[decision.action], reason=decision.reason,
            events=tuple(events), samples=tuple(step.samples),
            truth=self._adapter("truth") if hasattr(self.adapter, "truth") else None)
        return belief, decision, record

    # -- helpers ---------------------------------------------------------------------------

    def _top(self, belief: Any) -> tuple[tuple[str, float], ...]:
        return self.updater.top(belief, self.config.top_states)

    def _header(self, seed: int | None, t0: float, belief: Any, decision: Decision
                ) -> dict[str, object]:
        return {
            "model": self.model.source,
            "decisor": self.decisor.name,
            "config": self.config.as_json(),
            "monitors": [{"name": m.name, "kind": m.kind, "component": m.component,
                          **m.settings()} for m in self.monitors],
            "seed": seed,
            "t_start": t0,  # exact: a replay ticks from it
            "top_states": [[n, round(p, 6)] for n, p in self._top(belief)],
            "marginals": {k: round(p, 6) for k, p in self.updater.marginals(belief).items()},
            "belief": self.updater.describe(),
            "first_action": self.model.actions[decision.action],
            "reason": decision.reason,
        }

    def _adapter(self, hook: str, *args: object) -> Any:
        """Call the adapter's ``hook``; its exception becomes the run's stop reason."""
        try:
            return getattr(self.adapter, hook)(*args)
        except Exception as error:
            raise _AdapterFailed(f"adapter {hook}() raised {_describe(error)}") from error

    def _emit(self, what: str, payload: object) -> None:
        """Hand ``payload`` to every sink; a sink that raises is dropped, and the others and
        the run's result say so."""
        for sink in list(self.sinks):
            try:
                getattr(sink, what)(payload)
            except Exception as error:
                self.sinks.remove(sink)
                self.sink_errors.append(f"sink {type(sink).__name__}.{what}() raised "
                                        f"{_describe(error)}; dropped for the rest of the run")


def _describe(error: BaseException) -> str:
    return f"{type(error).__name__}: {error}"
