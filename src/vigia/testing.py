"""Public checks that a model, monitor, decisor, adapter or solver keeps vigia's contracts.

vigia's tests run them over every registered entry (the bundled ones and any plugin installed);
run them on your own before you register it. Each returns quietly or raises
:class:`CheckFailed` listing every broken rule. docs/architecture.md states the contracts.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from vigia.core.decision import Decision
from vigia.core.symptoms import Symptom
from vigia.core.telemetry import ActionOutcome, Telemetry
from vigia.decision.base import Decisor, ObservingDecisor
from vigia.errors import VigiaError
from vigia.model import POMDP, consistency_problems
from vigia.model.joint import all_observation_components
from vigia.monitors.base import Monitor
from vigia.solvers import MDPSolution, PointBasedResult
from vigia.supervisor import (
    Adapter,
    Clock,
    RunResult,
    StopReason,
    Supervisor,
    SupervisorConfig,
)


class CheckFailed(VigiaError, AssertionError):
    """What a check found: one broken rule a line, after the thing checked."""

    def __init__(self, what: str, problems: Sequence[str]) -> None:
        self.what, self.problems = what, list(problems)
        super().__init__(f"{what} breaks vigia's contract:\n  " + "\n  ".join(self.problems))


def _raise(what: str, problems: list[str]) -> None:
    if problems:
        raise CheckFailed(what, problems)


def check_model(model: POMDP) -> None:
    """A well-formed tabular POMDP: distributions where they must be, unique names, finite
    rewards, every action able to observe something."""
    problems = consistency_problems(model)
    for kind, names in (("state", model.states), ("action", model.actions),
                        ("observation", model.observations)):
        if len(set(names)) != len(names):
            problems.append(f"{kind} names repeat")
    if not problems:
        if not np.all(np.isfinite(model.R)):
            problems.append("the expected rewards R(a, s) are not all finite")
        for a, name in enumerate(model.actions):
            if not np.asarray(model.O[a].sum(axis=0)).ravel().any():
                problems.append(f"action {name} can produce no observation")
    _raise(f"model {model.source}", problems)


def _samples(seconds: float, dt: float = 0.1) -> list[Telemetry]:
    """Nominal telemetry: a robot driving straight at 0.3 m/s along its plan to (10, 0)."""
    out = []
    for i in range(int(seconds / dt)):
        t = i * dt
        x = 0.3 * t
        out.append(Telemetry(t, x, 0.0, 0.0, 0.3, 0.0, 0.3, 0.0,
                             np.array([[x, 0.0], [10.0, 0.0]]), (10.0, 0.0)))
    return out


def check_monitor(make: Callable[[], Monitor]) -> None:
    """A monitor (``make()`` builds one, e.g. its class) that follows the monitor contract:
    silent on nominal telemetry, never raising on bad samples (``nan``, duplicates, out of
    order: ignored and counted), symptoms naming itself and its component at the sample's time,
    and the same firings after :meth:`~vigia.monitors.Monitor.reset` as when new."""
    problems: list[str] = []
    monitor = make()
    what = f"monitor {getattr(monitor, 'name', monitor)!r}"
    if not isinstance(monitor, Monitor):
        _raise(what, [f"is a {type(monitor).__name__}, not a vigia.monitors.Monitor"])
    if not monitor.component:
        problems.append("reports no observation component")
    clean = _samples(30.0)
    try:
        fired = [monitor.check(s) for s in clean]
    except Exception as error:
        _raise(what, [f"check() raised {type(error).__name__}: {error} on nominal telemetry"])
    if any(f is not None for f in fired):
        first = next(f for f in fired if f is not None)
        problems.append(f"fires on nominal telemetry (a robot driving along its plan): "
                        f"{first.why!r} at t={first.t:g}")
    monitor.reset()
    bad = [clean[0], clean[0], Telemetry(math.nan, 0, 0, 0, 0, 0, 0, 0), clean[5], clean[3]]
    ignored_before = sum(monitor.ignored.values())
    try:
        for sample in bad:
            monitor.check(sample)
    except Exception as error:
        problems.append(f"check() raised {type(error).__name__}: {error} on a bad sample "
                        "(it must ignore and count it)")
    else:
        if sum(monitor.ignored.values()) - ignored_before < 3:
            problems.append("did not count the duplicate, the nan and the out-of-order sample "
                            f"as ignored (ignored: {dict(monitor.ignored)})")
    stuck = [Telemetry(s.t, 1.0, 0.0, 0.0, 0.0, 0.0, 0.3, 0.0, s.path, s.goal) for s in clean]
    runs = []
    for fresh in (make(), monitor):
        fresh.reset()
        try:
            runs.append([(f.t, f.why) for s in stuck if (f := fresh.check(s)) is not None])
        except Exception as error:
            problems.append(f"check() raised {type(error).__name__}: {error}")
            runs.append([])
    if runs[0] != runs[1]:
        problems.append("fires differently after reset() than when new: reset() must forget "
                        "everything")
    for sample in stuck:
        if (f := make().check(sample)) is not None and not isinstance(f, Symptom):
            problems.append(f"check() returned a {type(f).__name__}, not a Symptom or None")
            break
    fresh = make()
    for sample in stuck:
        symptom = fresh.check(sample)
        if isinstance(symptom, Symptom) and (
                symptom.monitor != fresh.name or symptom.component != fresh.component
                or symptom.t != sample.t):
            problems.append(f"its symptom names {symptom.monitor!r}/{symptom.component!r} at "
                            f"t={symptom.t:g}, not itself ({fresh.name!r}/{fresh.component!r}) "
                            f"at the sample's time {sample.t:g}")
            break
    _raise(what, problems)


def _beliefs(model: POMDP, count: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    S = model.num_states
    beliefs = rng.dirichlet(np.full(S, 0.3), size=count)
    beliefs[0] = model.start
    beliefs[1] = np.full(S, 1.0 / S)
    beliefs[2] = np.eye(S)[0]
    return beliefs


def check_decisor(decisor: Decisor, model: POMDP, *, beliefs: int = 64, seed: int = 0) -> None:
    """A decisor that follows the policy interface on ``model``: ``decide(belief)`` returns a
    :class:`~vigia.core.decision.Decision` with a valid action, its name and a reason;
    ``decide_batch`` agrees with ``decide`` (one row per episode after ``start_batch`` for an
    :class:`~vigia.decision.ObservingDecisor`); the same belief after ``reset()`` gives the same
    action; ``observe(action, observation)`` accepts every index of the model."""
    what = f"decisor {getattr(decisor, 'name', type(decisor).__name__)!r} on {model.source}"
    problems: list[str] = []
    if not isinstance(decisor, Decisor):
        _raise(what, [f"is a {type(decisor).__name__}, not a vigia.decision.Decisor"])
    points = _beliefs(model, beliefs, seed)
    decisor.reset()
    single = []
    for b in points:
        try:
            d = decisor.decide(b)
        except Exception as error:
            _raise(what, [f"decide() raised {type(error).__name__}: {error}"])
        if not isinstance(d, Decision):
            _raise(what, [f"decide() returned a {type(d).__name__}, not a Decision"])
        if not (isinstance(d.action, int | np.integer) and 0 <= d.action < model.num_actions):
            problems.append(f"decide() chose action {d.action!r}, not an index in "
                            f"0..{model.num_actions - 1}")
            break
        if d.decisor != decisor.name or not d.reason:
            problems.append(f"its Decision names {d.decisor!r} (not {decisor.name!r}) or gives "
                            "no reason")
            break
        single.append(int(d.action))
    if not problems:
        decisor.reset()
        if isinstance(decisor, ObservingDecisor):  # its memory is per episode of the batch
            decisor.start_batch(len(points))
        batch = np.asarray(decisor.decide_batch(points))
        if batch.shape != (len(points),) or batch.tolist() != single:
            differ = [i for i, (x, y) in enumerate(zip(batch.tolist(), single, strict=False))
                      if x != y]
            problems.append(f"decide_batch() disagrees with decide() (shape {batch.shape}; "
                            f"beliefs {differ[:5]} differ)")
        decisor.reset()
        if int(decisor.decide(points[0]).action) != single[0]:
            problems.append("after reset() the same belief gets another action")
    try:
        for a in range(model.num_actions):
            decisor.observe(a, model.num_observations - 1)
        decisor.reset()
    except Exception as error:
        problems.append(f"observe() or reset() raised {type(error).__name__}: {error}")
    _raise(what, problems)


class _Checked:
    """An adapter's hooks, with what they return checked as the run goes."""

    def __init__(self, adapter: Adapter, components: frozenset[str]) -> None:
        self.adapter, self.components = adapter, components
        self.problems: list[str] = []
        self.last_t = -math.inf

    def _note(self, problem: str) -> None:
        if problem not in self.problems:
            self.problems.append(problem)

    def reset(self, seed: int | None) -> None:
        self.adapter.reset(seed)

    def finished(self) -> bool:
        done = self.adapter.finished()
        if not isinstance(done, bool | np.bool_):
            self._note(f"finished() returned a {type(done).__name__}, not a bool")
        return bool(done)

    def telemetry(self) -> Sequence[Telemetry]:
        samples = list(self.adapter.telemetry())
        for s in samples:
            if not isinstance(s, Telemetry):
                self._note(f"telemetry() gave a {type(s).__name__}, not a Telemetry")
            elif s.t < self.last_t:
                self._note(f"telemetry() went back in time ({s.t:g} after {self.last_t:g})")
            else:
                self.last_t = s.t
        return samples

    def start(self, action: str) -> None:
        self.adapter.start(action)

    def poll_outcome(self) -> ActionOutcome | None:
        outcome = self.adapter.poll_outcome()
        if outcome is not None:
            if not isinstance(outcome, ActionOutcome):
                self._note(f"poll_outcome() returned a {type(outcome).__name__}, not an "
                           "ActionOutcome or None")
            elif not set(outcome.components) <= self.components:
                self._note(f"poll_outcome() reported {sorted(outcome.components)}, not "
                           f"observation components of the model")
        return outcome

    def stop(self) -> None:
        self.adapter.stop()

    def __getattr__(self, name: str) -> Any:  # optional hooks (truth) pass through
        return getattr(self.adapter, name)


def check_adapter(adapter: Adapter, model: POMDP, clock: Clock, *, seconds: float = 30.0,
                  seed: int = 0, config: SupervisorConfig | None = None) -> RunResult:
    """An adapter that the supervisor can drive on ``model``: ``seconds`` of a real run on
    ``clock``, every hook's answer checked (telemetry as :class:`Telemetry` in time order,
    outcomes as :class:`ActionOutcome` naming the model's observation components, ``finished``
    a bool) and the run not ended by the adapter's failure. The run's result, to look at."""
    checked = _Checked(adapter, frozenset(all_observation_components(model)))
    supervisor = Supervisor(model, checked, clock=clock, config=config)  # type: ignore[arg-type]
    what = f"adapter {type(adapter).__name__}"
    try:
        result = supervisor.run(seed=seed, duration=seconds)
    except Exception as error:
        _raise(what, [*checked.problems, f"the run failed: {type(error).__name__}: {error}"])
        raise
    problems = list(checked.problems)
    if result.reason is StopReason.ADAPTER_ERROR:
        problems.append(f"the run stopped on the adapter's failure: {result.message}")
    if not result.steps:
        problems.append("the run made no step")
    _raise(what, problems)
    return result


def check_solver(solve: Callable[..., object], model: POMDP, **options: Any) -> object:
    """A solver (``solve(model, **options)``) that returns a policy for ``model``: an
    :class:`~vigia.solvers.MDPSolution` whose policy is greedy in its ``Q`` and ``V = max Q``,
    or a point-based result whose alpha vectors act in ``model`` with ``lower <= upper`` and
    ``lower`` their value at the start belief. What it returned, to look at."""
    found = solve(model, **options)
    problems: list[str] = []
    what = f"solver {getattr(solve, '__name__', solve)!r} on {model.source}"
    S, A = model.num_states, model.num_actions
    if isinstance(found, MDPSolution):
        if found.Q.shape != (A, S) or found.V.shape != (S,) or found.policy.shape != (S,):
            _raise(what, [f"shapes Q {found.Q.shape}, V {found.V.shape}, policy "
                          f"{found.policy.shape}; expected ({A}, {S}), ({S},), ({S},)"])
        if not np.all(np.isfinite(found.Q)):
            problems.append("Q has non-finite entries")
        if not np.allclose(found.V, found.Q.max(axis=0), atol=1e-9):
            problems.append("V is not max_a Q(a, s)")
        chosen = found.Q[found.policy, np.arange(S)]
        if np.any(chosen < found.Q.max(axis=0) - 1e-9 * (1 + np.abs(chosen))):
            problems.append("the policy is not greedy in Q")
    elif isinstance(found, PointBasedResult):
        try:
            found.alpha.check_for(model)
        except VigiaError as error:
            problems.append(str(error))
        else:
            if not found.lower <= found.upper + 1e-9:
                problems.append(f"lower bound {found.lower} above upper bound {found.upper}")
            if abs(found.alpha.value(model.start) - found.lower) > 1e-6 * (1 + abs(found.lower)):
                problems.append(f"lower bound {found.lower} is not the vectors' value at the "
                                f"start belief ({found.alpha.value(model.start)})")
    else:
        problems.append(f"returned a {type(found).__name__}, not an MDPSolution or a "
                        "PointBasedResult")
    _raise(what, problems)
    return found


__all__ = ["CheckFailed", "check_adapter", "check_decisor", "check_model", "check_monitor",
           "check_solver"]
