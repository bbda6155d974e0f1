"""Sweeps over model numbers, monitor settings, decisors and seeds, on any backend.

:func:`sweep` runs every setting of a :class:`SweepSpec` with every seed on local processes, a
Ray cluster or a Dask cluster (:mod:`vigia.sweep.backends`) and gathers a :class:`SweepResult`:
one row per setting with each metric's mean over the seeds, and for a one-at-a-time sweep the
tornado of which numbers move the chosen metric most.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from vigia.errors import UnknownNameError
from vigia.sweep.backends import BACKENDS, TASK_TIMEOUT, Progress, SweepError, run_tasks
from vigia.sweep.spec import Param, Setting, SweepSpec, parse_spec, read_spec
from vigia.sweep.tasks import Task, TaskResult, run_task


@dataclass(frozen=True)
class Bar:
    """One number of a one-at-a-time sweep: the metric at its low and high end."""

    name: str
    low_value: float
    high_value: float
    low: float
    high: float

    @property
    def spread(self) -> float:
        return abs(self.high - self.low)


@dataclass(frozen=True)
class SweepResult:
    """Every setting's metrics (means over the seeds) and how they were computed."""

    spec: SweepSpec
    settings: tuple[Setting, ...]
    results: tuple[TaskResult, ...]
    backend: str
    workers: int

    @property
    def columns(self) -> list[str]:
        names: dict[str, None] = {}
        for r in self.results:
            names.update(dict.fromkeys(k for k, _ in r.metrics))
        return list(names)

    def means(self) -> list[dict[str, float] | str]:
        """Per setting, each metric's mean over the seeds, or why the setting makes no model."""
        found: list[dict[str, float] | str] = []
        for s in self.settings:
            mine = [r for r in self.results if r.setting == s.index]
            invalid = next((r.invalid for r in mine if r.invalid), "")
            if invalid:
                found.append(invalid)
                continue
            sums: dict[str, list[float]] = {}
            for r in mine:
                for k, v in r.metrics:
                    sums.setdefault(k, []).append(v)
            found.append({k: math.fsum(v) / len(v) for k, v in sums.items()})
        return found

    @property
    def metric(self) -> str:
        """The column the tornado ranks: the spec's, or the first."""
        columns = self.columns
        if self.spec.metric is None:
            return columns[0] if columns else ""
        if self.spec.metric not in columns:
            raise UnknownNameError("metric", self.spec.metric, columns)
        return self.spec.metric

    def tornado(self) -> list[Bar]:
        """For a one-at-a-time sweep, each number's low and high result, biggest spread first;
        numbers whose changed value makes no model are left out."""
        if self.spec.mode != "one-at-a-time":
            return []
        metric, means = self.metric, self.means()
        base = means[0]
        if isinstance(base, str):
            raise SweepError(f"the model as it is makes no model: {base}")
        ends: dict[str, dict[int, tuple[float, float]]] = {}
        for s, m in zip(self.settings, means, strict=True):
            if s.param is not None and not isinstance(m, str):
                ends.setdefault(s.param, {})[s.side] = (s.values[0][1], m[metric])
        bars = [Bar(name, e[-1][0], e[1][0], e[-1][1], e[1][1])
                for name, e in ends.items() if -1 in e and 1 in e]
        return sorted(bars, key=lambda b: (-b.spread, b.name))

    def table(self) -> str:
        """A fixed-width table: one line per setting, one column per metric (the same text for
        the same spec and seeds on every backend and any number of workers)."""
        columns = self.columns
        width = max([len("setting"), *(len(s.label) for s in self.settings)])
        width = min(width, 60)
        head = f"{'setting':<{width}}" + "".join(f"  {c:>{max(10, len(c))}}" for c in columns)
        lines = [head, "-" * len(head)]
        for s, m in zip(self.settings, self.means(), strict=True):
            label = s.label if len(s.label) <= width else s.label[:width - 3] + "..."
            if isinstance(m, str):
                lines.append(f"{label:<{width}}  invalid: {m}")
                continue
            lines.append(f"{label:<{width}}" + "".join(
                f"  {_cell(m.get(c)):>{max(10, len(c))}}" for c in columns))
        return "\n".join(lines)

    def to_json(self) -> dict[str, object]:
        return {
            "source": self.spec.source, "target": self.spec.target, "mode": self.spec.mode,
            "model": self.spec.model, "decisors": list(self.spec.decisors),
            "seeds": list(self.spec.seeds), "backend": self.backend, "workers": self.workers,
            "metric": self.metric,
            "settings": [{"label": s.label, "values": dict(s.values),
                          **({"invalid": m} if isinstance(m, str) else {"metrics": m})}
                         for s, m in zip(self.settings, self.means(), strict=True)],
            "tornado": [{"name": b.name, "low_value": b.low_value, "high_value": b.high_value,
                         "low": b.low, "high": b.high} for b in self.tornado()],
        }


def _cell(value: float | None) -> str:
    return "-" if value is None else f"{value:.4f}"


def tasks_of(spec: SweepSpec) -> list[Task]:
    """Every task of ``spec``: each setting with each seed, in the table's order."""
    return [Task(spec, s, seed) for s in spec.settings() for seed in spec.seeds]


def sweep(spec: SweepSpec, *, backend: str = "local", address: str | None = None,
          workers: int = 1, progress: Progress | None = None,
          task_timeout: float = TASK_TIMEOUT) -> SweepResult:
    """Run every task of ``spec`` on ``backend`` and gather the result."""
    tasks = tasks_of(spec)
    results = run_tasks(tasks, backend=backend, address=address, workers=workers,
                        progress=progress, task_timeout=task_timeout)
    return SweepResult(spec, tuple(spec.settings()), tuple(results), backend, workers)


__all__ = [
    "BACKENDS", "Bar", "Param", "Setting", "SweepError", "SweepResult", "SweepSpec", "Task",
    "TaskResult", "parse_spec", "read_spec", "run_task", "sweep", "tasks_of",
]
