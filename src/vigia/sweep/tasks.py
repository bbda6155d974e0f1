"""One unit of a sweep's work, and what it measures: a plain function any worker can run.

A :class:`Task` is one setting and one seed; :func:`run_task` builds the model with the setting's
numbers and runs the target on it, returning a :class:`TaskResult` with its metrics. It reads no
global state and draws only from its seed, so every backend (local processes, Ray, Dask) gives the
same numbers for the same task.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from vigia.decision import solved_decisor
from vigia.errors import UnknownNameError, VigiaError
from vigia.explain import load_script, replay
from vigia.formats.factored import parse_factored
from vigia.formats.numbers import with_numbers
from vigia.sim.evaluation import evaluate
from vigia.sweep.spec import MONITOR_PREFIX, Setting, SweepSpec

#: The shipped scripts the ``scripts`` target replays, with the paper's order of recoveries.
SCRIPT_RECOVERIES = {"blocked-corridor": ("GO", "NP"), "invisible-obstacle": ("MA", "NP")}


@dataclass(frozen=True)
class Task:
    """One setting of ``spec`` run with one seed."""

    spec: SweepSpec
    setting: Setting
    seed: int


@dataclass(frozen=True)
class TaskResult:
    """A task's metrics by column name, or why its setting makes no model."""

    setting: int
    seed: int
    metrics: tuple[tuple[str, float], ...] = ()
    invalid: str = ""


def run_task(task: Task) -> TaskResult:
    """Run ``task``; a setting whose numbers make no model is reported, not raised."""
    spec, setting = task.spec, task.setting
    model_values = {k: v for k, v in setting.values if not k.startswith(MONITOR_PREFIX)}
    monitor_values = {k: v for k, v in setting.values if k.startswith(MONITOR_PREFIX)}
    try:
        model = _model(spec, model_values)
    except VigiaError as error:
        return TaskResult(setting.index, task.seed, invalid=str(error).splitlines()[0])
    if spec.target == "evaluate":
        metrics = _evaluate(spec, model, task.seed)
    elif spec.target == "bench":
        metrics = _bench(spec, model, monitor_values, task.seed)
    else:
        metrics = _scripts(model)
    return TaskResult(setting.index, task.seed, tuple(metrics.items()))


def _model(spec: SweepSpec, values: dict[str, float]):
    text = with_numbers(spec.model_text, values, spec.model) if values else spec.model_text
    return parse_factored(text, f"{spec.model} (swept)").compile()


def _evaluate(spec: SweepSpec, model: object, seed: int) -> dict[str, float]:
    found = evaluate(model, episodes=spec.episodes, seed=seed, strategies=list(spec.decisors),
                     starts=list(spec.starts), progress=False)
    return {f"{r.strategy}/{r.start}": r.mean for r in found.results}


def _bench(spec: SweepSpec, model: object, monitors: dict[str, float], seed: int
           ) -> dict[str, float]:
    from vigia.bench.runner import run_scenario  # the bench extra, only for this target
    from vigia.bench.scenario import load_scenario

    metrics: dict[str, float] = {}
    for name in spec.scenarios:
        scenario = _with_monitors(load_scenario(name), monitors)
        for decisor in spec.decisors:
            run = run_scenario(scenario, model, seed=seed,
                               decisor=solved_decisor(decisor, model))
            metrics[f"{scenario.name}/{decisor} reached"] = float(run.reached_goal)
            metrics[f"{scenario.name}/{decisor} time"] = round(run.duration, 3)
    return metrics


def _with_monitors(scenario, values: dict[str, float]):
    """``scenario`` with monitor settings ``monitors.NAME.KEY`` replaced."""
    if not values:
        return scenario
    config = {k: dict(v) if isinstance(v, dict) else v for k, v in scenario.config.items()}
    monitors = {k: dict(v) for k, v in config.get("monitors", {}).items()}
    for key, value in values.items():
        _, name, setting = key.split(".")
        if name not in monitors:
            raise UnknownNameError(f"monitor of {scenario.source}", name, monitors)
        monitors[name][setting] = value
    config["monitors"] = monitors
    return dataclasses.replace(scenario, config=config)


def _scripts(model: object) -> dict[str, float]:
    """For each shipped script: 1 where the run is the script's exactly (``kept``) or keeps
    the paper's order of recoveries (``order``), else 0 (a run the script cannot answer too)."""
    mls = solved_decisor("MLS", model)
    metrics: dict[str, float] = {}
    for name, recoveries in SCRIPT_RECOVERIES.items():
        script = load_script(name)
        try:
            actions = tuple(s.action for s in replay(script, model, mls))
        except VigiaError:  # the decisor chose an action the script has no answer for
            actions = ()
        kept = actions == script.expect
        metrics[f"{name} kept"] = float(kept)
        metrics[f"{name} order"] = float(kept or (
            bool(actions) and tuple(a for a in actions if a != "FP") == recoveries))
    return metrics
