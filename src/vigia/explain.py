"""Scripted runs: replay what the world returns, let a decisor choose, and show why.

A script (TOML; ``src/vigia/data/scripts/*.toml`` ship, users write their own) describes the world
as *phases*. In each phase it says, for every action the supervisor may take, which joint
observation the world returns (``FP = "EPM"``) and, optionally, which phase follows
(``NP = { observe = "ALT", then = "free" }``). The decisor is not scripted: it picks each action
from the exact belief, so a script is a test of the model and the decisor together. ``expect``,
when given, is the action sequence the run should show under ``decisor`` (default MLS; the
paper's sequences, for the shipped scripts). An action that can observe nothing (RL, MA, SH, GU
in the robot model) returns ``none`` unless the phase says otherwise::

    description = "A corridor on the planned path is blocked."
    steps = 6
    decisor = "MLS"
    expect = ["FP", "FP", "GO", "NP", "FP", "FP"]

    [phases.blocked]        # the first phase is where the run starts
    FP = "EPM"
    GO = "none"
    NP = { observe = "ALT", then = "free" }

    [phases.free]
    FP = "none"

An observation is written as in the model's export: fired components joined by ``_`` (in any
order), or ``none``.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from importlib.resources import files
from pathlib import Path

import numpy as np

from vigia.belief import BeliefUpdater
from vigia.core.decision import Decision
from vigia.core.io import Budget, Cost, parse_toml, read_text
from vigia.decision import Decisor
from vigia.errors import ConfigError, UnknownNameError
from vigia.model import POMDP
from vigia.model.factored import NONE
from vigia.model.joint import (
    component_marginals,
    observation_components,
    observation_index,
    top_states,
)
from vigia.supervisor.step import step
from vigia.supervisor.trace import StepRecord

#: How many of the most likely states a step shows.
TOP_STATES = 3
#: What one step of a replay costs beyond its belief of 8 bytes a state (bytes, CPU seconds;
#: the robot model's steps, measured with benchmarks/bench_budget.py): the decision, the
#: update, the Step with its marginals and top states.
_STEP = (1600, 80e-6)


@dataclass(frozen=True)
class Outcome:
    """What the world returns for one action in one phase, and the phase that follows."""

    observation: str
    then: str | None = None


@dataclass(frozen=True)
class Script:
    """A scripted world: phases of per-action outcomes, a length, and the expected actions."""

    name: str
    description: str
    steps: int
    phases: dict[str, dict[str, Outcome]]
    expect: tuple[str, ...] | None = None
    #: The strategy ``expect`` is for.
    decisor: str = "MLS"
    #: The file (or shipped name) it was read from, for messages.
    source: str = "<script>"

    @property
    def first_phase(self) -> str:
        return next(iter(self.phases))


@dataclass(frozen=True, eq=False)
class ScriptRun:
    """A scripted run: the decision before the first step, then one supervisor
    :class:`~vigia.supervisor.StepRecord` per step (a script has no clock: step ``i`` spans
    ``[i - 1, i]``), the phase each step ran in and the belief after it. Iterating it gives the
    records."""

    first: Decision
    steps: tuple[StepRecord, ...]
    phases: tuple[str, ...]
    beliefs: tuple[np.ndarray, ...] = field(repr=False)

    def __iter__(self) -> Iterator[StepRecord]:
        return iter(self.steps)

    def __len__(self) -> int:
        return len(self.steps)

    def __getitem__(self, index: int) -> StepRecord:
        return self.steps[index]

    @property
    def actions(self) -> tuple[str, ...]:
        return tuple(s.action for s in self.steps)

    def reasons(self) -> tuple[str, ...]:
        """Why each step's action was chosen (the decision that preceded the step)."""
        return (self.first.reason, *(s.reason for s in self.steps[:-1]))[:len(self.steps)]

    def as_json(self) -> list[dict[str, object]]:
        """One object per step: its action and why, what came back, the belief after it."""
        return [{"step": s.index, "phase": phase, "action": s.action, "reason": reason,
                 "observation": s.observation,
                 "top_states": [{"state": n, "probability": p} for n, p in s.top_states],
                 "marginals": s.marginals}
                for s, phase, reason in zip(self.steps, self.phases, self.reasons(),
                                            strict=True)]


def shipped_scripts() -> tuple[str, ...]:
    """The names of the scripts that ship with vigia."""
    folder = files("vigia.data").joinpath("scripts")
    return tuple(sorted(p.name.removesuffix(".toml") for p in folder.iterdir()
                        if p.name.endswith(".toml")))


def load_script(spec: str | Path) -> Script:
    """The script ``spec`` names: a shipped name (``blocked-corridor``) or a TOML file's path."""
    if str(spec) in shipped_scripts():
        resource = files("vigia.data").joinpath("scripts").joinpath(f"{spec}.toml")
        return parse_script(read_text(resource, what="script"), str(spec))
    path = Path(spec)
    if not os.path.isfile(path):  # False for a name too long (Path.is_file raises)
        raise UnknownNameError("script (a shipped name or a file)", str(spec), shipped_scripts())
    return parse_script(read_text(path, what="script"), str(path))


def parse_script(text: str, source: str) -> Script:
    """Read a script's TOML text; every mistake is a :class:`ConfigError` naming ``source``."""
    data = parse_toml(text, source)
    known = {"description", "steps", "decisor", "expect", "phases"}
    for key in data:
        if key not in known:
            raise ConfigError(f"{source}: unknown key {key!r}; a script has {sorted(known)}")
    steps = data.get("steps")
    if not isinstance(steps, int) or isinstance(steps, bool) or steps < 1:
        raise ConfigError(f"{source}: 'steps' must be a positive integer, found {steps!r}")
    expect = data.get("expect")
    if expect is not None and (not isinstance(expect, list)
                               or not all(isinstance(a, str) for a in expect)):
        raise ConfigError(f"{source}: 'expect' must be a list of action names, found {expect!r}")
    raw = data.get("phases")
    if not isinstance(raw, dict) or not raw:
        raise ConfigError(f"{source}: needs [phases.NAME] tables, one per situation of the world")
    phases: dict[str, dict[str, Outcome]] = {}
    for phase, table in raw.items():
        if not isinstance(table, dict):
            raise ConfigError(f"{source}: phases.{phase} must be a table of ACTION = outcome")
        phases[phase] = {a: _outcome(v, f"{source}: phases.{phase}.{a}") for a, v in table.items()}
    for phase, table in phases.items():
        for action, outcome in table.items():
            if outcome.then is not None and outcome.then not in phases:
                raise ConfigError(f"{source}: phases.{phase}.{action} goes to phase "
                                  f"{outcome.then!r}, which the script does not define "
                                  f"(phases: {', '.join(phases)})")
    decisor = data.get("decisor", "MLS")
    if not isinstance(decisor, str):
        raise ConfigError(f"{source}: 'decisor' must be a strategy name, found {decisor!r}")
    description = str(data.get("description", ""))
    return Script(Path(source).stem if source.endswith(".toml") else source, description, steps,
                  phases, tuple(expect) if expect is not None else None, decisor, source)


def _outcome(value: object, where: str) -> Outcome:
    if isinstance(value, str):
        return Outcome(value)
    if isinstance(value, dict) and isinstance(value.get("observe"), str) and set(value) <= {
            "observe", "then"} and isinstance(value.get("then", ""), str):
        return Outcome(value["observe"], value.get("then"))
    raise ConfigError(f"{where}: expected an observation name or {{ observe = \"...\", "
                      f"then = \"PHASE\" }}, found {value!r}")


def _observation(model: POMDP, name: str, where: str) -> int:
    fired = [] if name == NONE else name.split("_")
    try:
        return observation_index(model, fired)
    except UnknownNameError as error:
        raise ConfigError(f"{where}: {error}") from None


def _possible(model: POMDP, action: int) -> np.ndarray:
    """The observations ``action`` can produce, from some next state."""
    return np.flatnonzero(np.asarray(model.O[action].sum(axis=0)).ravel() > 0)


def _only_outcome(model: POMDP, action: int) -> Outcome | None:
    """The one observation ``action`` can produce, when it can produce only one (eq. 5)."""
    possible = _possible(model, action)
    return Outcome(model.observations[possible[0]]) if possible.size == 1 else None


def check_script(script: Script, model: POMDP) -> None:
    """Raise :class:`ConfigError` where ``script`` names an action or observation ``model`` lacks,
    or an observation its action can never make."""
    for action in script.expect or ():
        if action not in model.actions:
            raise ConfigError(f"{script.source}: expect: "
                              f"{UnknownNameError('action', action, model.actions)}")
    for phase, table in script.phases.items():
        for action, outcome in table.items():
            where = f"{script.source}: phases.{phase}.{action}"
            if action not in model.actions:
                raise ConfigError(f"{where}: {UnknownNameError('action', action, model.actions)}")
            z = _observation(model, outcome.observation, where)
            if z not in _possible(model, model.action_index(action)):
                raise ConfigError(f"{where}: {action} can never observe {model.observations[z]} "
                                  f"in {model.source}")


def replay(script: Script, model: POMDP, decisor: Decisor) -> ScriptRun:
    """Run ``script`` on ``model``: the decisor acts from the exact belief, the script answers;
    each step is one :func:`vigia.supervisor.step.step`."""
    check_script(script, model)
    Budget.default().check(script.source, f"{script.steps} steps of {model.num_states} states",
                           [Cost("steps", script.steps, _STEP[0] + 8 * model.num_states,
                                 _STEP[1])], "lower 'steps'")
    updater = BeliefUpdater(model)
    belief = model.start.copy()
    phase = script.first_phase
    decisor.reset()
    first = decision = decisor.decide(belief)
    steps: list[StepRecord] = []
    phases: list[str] = []
    beliefs: list[np.ndarray] = []
    for index in range(1, script.steps + 1):
        action = model.actions[decision.action]
        outcome = script.phases[phase].get(action) or _only_outcome(model, decision.action)
        where = f"{script.source}: step {index}, phase {phase}"
        if outcome is None:
            raise ConfigError(f"{where}: the decisor chose {action} ({decision.reason}), and the "
                              f"script does not say what the world returns for it; add "
                              f"{action} = \"OBSERVATION\" to [phases.{phase}]")
        z = _observation(model, outcome.observation, f"{where}, {action}")
        done = step(updater, decisor, belief, decision.action, z)
        if done.impossible is not None:
            raise ConfigError(f"{where}: {model.source}: {done.impossible}; the model says it "
                              "cannot happen: check the script's observations and the model's "
                              "observation probabilities")
        belief, decision = done.belief, done.decision
        steps.append(StepRecord(
            index=index, t_start=float(index - 1), t_end=float(index), action=action,
            ended_by="outcome", outcome=observation_components(model, z),
            outcome_note=f"phase {phase}", symptoms=(), observation=model.observations[z],
            top_states=top_states(model, belief, TOP_STATES),
            marginals=component_marginals(model, belief),
            next_action=model.actions[decision.action], reason=decision.reason))
        phases.append(phase)
        beliefs.append(belief)
        phase = outcome.then or phase
    return ScriptRun(first, tuple(steps), tuple(phases), tuple(beliefs))
