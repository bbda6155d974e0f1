"""Recorded runs for learning: supervision traces, rosbag2 recordings, simulated trajectories.

A trace (:class:`~vigia.supervisor.JsonlTrace`) gives each step's action and joint observation,
and where the robot's adapter knows it (the bench does) the components truly active after the
step, ``truth``: a list (exactly these are active) or a mapping of components to booleans (only
these are known). A bag is replayed through the monitors (:func:`vigia.ros.replay`): a bag vigia
recorded repeats its recorded actions and outcomes, and a foreign bag is read as the robot's own
stack following its path throughout (FP), since nothing in it says which recovery ran when.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from vigia.decision.base import Decision, Decisor
from vigia.errors import VigiaError, did_you_mean
from vigia.learn.em import LearnError, Runs
from vigia.model import POMDP
from vigia.model.factored import FactoredModel
from vigia.supervisor.trace import read_trace

if TYPE_CHECKING:
    from vigia.monitors import Monitor
    from vigia.ros import Topics
    from vigia.supervisor import SupervisorConfig

    BagSetup = tuple[SupervisorConfig, Sequence[Monitor]]

#: The observation a trace writes for an FP step without usable telemetry.
UNOBSERVED = "unobserved"
#: The fields every step record must have for learning.
STEP_FIELDS = ("action", "observation")


class _Labels:
    """Distinct label masks over the states, numbered in order of first use."""

    def __init__(self, model: FactoredModel) -> None:
        self.model = model
        self.names = [c.name for c in model.components]
        self.masks: list[np.ndarray] = []
        self.index: dict[bytes, int] = {}

    def mask(self, truth: Any, where: str) -> np.ndarray:
        """The 0/1 states ``truth`` allows: a list of the active components, or a mapping."""
        if isinstance(truth, list | tuple):
            known = {name: True for name in truth} | {n: False for n in self.names
                                                      if n not in truth}
        elif isinstance(truth, Mapping):
            known = dict(truth)
        else:
            raise LearnError(f"{where}: 'truth' must be a list of the active components or an "
                             f"object of components to true/false, found {truth!r}")
        mask = np.ones(self.model.num_states)
        for name, active in known.items():
            if name not in self.names:
                raise LearnError(f"{where}: the truth names {name!r}, no state component of "
                                 f"{self.model.source}{did_you_mean(str(name), self.names)} "
                                 f"(its components: {' '.join(self.names)}): a trace of "
                                 "another model?")
            if not isinstance(active, bool):
                raise LearnError(f"{where}: truth of {name} must be true or false, "
                                 f"found {active!r}")
            k = self.names.index(name)
            mask *= (self.model.state_values[:, k] > 0) == active
        return mask

    def add(self, truth: Any, where: str) -> int:
        mask = self.mask(truth, where)
        key = mask.tobytes()
        if key not in self.index:
            self.index[key] = len(self.masks)
            self.masks.append(mask)
        return self.index[key]

    def array(self) -> np.ndarray:
        return np.array(self.masks).reshape(len(self.masks), self.model.num_states)


def from_records(model: FactoredModel, records: Sequence[Mapping[str, Any]], source: str,
                 lines: Sequence[int] | None = None) -> Runs:
    """The runs of one trace's records (``kind`` ``run`` starts a run, ``step`` adds a step)."""
    flat = model.compile()
    labels = _Labels(model)
    actions, observations, label_of, where = [], [], [], []
    offsets, starts, names = [0], [], []
    lines = lines or list(range(1, len(records) + 1))
    components = [c.name for c in model.components]
    for record, line in zip(records, lines, strict=True):
        at = f"{source}:{line}"
        if not isinstance(record, Mapping) or "kind" not in record:
            raise LearnError(f"{at}: not a trace record (an object with a 'kind'); is "
                             f"{source} a vigia trace?")
        if record["kind"] == "run":
            marginals = record.get("marginals")
            if not isinstance(marginals, Mapping):
                raise LearnError(f"{at}: the run header lacks 'marginals'; a vigia trace's "
                                 "header names the model's components there")
            if list(marginals) != components:
                raise LearnError(f"{at}: a trace of another model: its components are "
                                 f"{' '.join(map(str, marginals))}, those of {model.source} "
                                 f"{' '.join(components)}; give --model the model it ran")
            if len(names):
                offsets.append(len(actions))
            start = flat.start.copy()
            if "truth" in record:
                start = start * labels.mask(record["truth"], at)
                if start.sum() <= 0:
                    raise LearnError(f"{at}: the truth at the start, {record['truth']!r}, is "
                                     f"impossible under the start of {model.source}")
                start /= start.sum()
            starts.append(start)
            names.append(f"{source}:{line}" if names else source)
        elif record["kind"] == "step":
            if not names:
                raise LearnError(f"{at}: a step before the run header; the trace lacks its "
                                 "first line (kind 'run')")
            missing = [f for f in STEP_FIELDS if f not in record]
            if missing:
                raise LearnError(f"{at}: the step record lacks {' and '.join(missing)}; "
                                 "learning needs each step's action and observation")
            action, seen = record["action"], record["observation"]
            if action not in flat.actions:
                raise LearnError(f"{at}: action {action!r} is not an action of {model.source}"
                                 f"{did_you_mean(str(action), flat.actions)} (its actions: "
                                 f"{' '.join(flat.actions)})")
            if seen != UNOBSERVED and seen not in flat.observations:
                raise LearnError(f"{at}: observation {seen!r} is not a joint observation of "
                                 f"{model.source}{did_you_mean(str(seen), flat.observations)}")
            actions.append(flat.actions.index(action))
            observations.append(-1 if seen == UNOBSERVED else flat.observations.index(seen))
            label_of.append(labels.add(record["truth"], at) if record.get("truth") is not None
                            else -1)
            where.append(at)
    if not names:
        raise LearnError(f"{source}: no run header (kind 'run'): not a vigia trace")
    offsets.append(len(actions))
    return Runs(np.array(actions, dtype=np.int64), np.array(observations, dtype=np.int64),
                np.array(offsets, dtype=np.int64), np.array(starts),
                np.array(label_of, dtype=np.int64), labels.array(), tuple(names), tuple(where))


def read_trace_runs(model: FactoredModel, path: str | Path) -> Runs:
    """The runs of the JSON-lines trace at ``path``."""
    try:
        records = read_trace(path)
    except OSError as error:
        raise LearnError(f"{path}: cannot read it: {error.strerror or error}") from None
    except UnicodeDecodeError:
        raise LearnError(f"{path}: not a text file; give a trace (.jsonl) or a bag") from None
    return from_records(model, records, str(path))


class RecordedActions(Decisor):
    """Replays a recording's own actions in order (then FP): the replay then repeats the run."""

    name = "RECORDED"

    def __init__(self, model: POMDP, actions: Iterable[str]) -> None:
        self._actions = [model.action_index(a) for a in actions]
        self._fp = model.action_index("FP")
        self._next = 0

    def reset(self) -> None:
        self._next = 0

    def decide(self, belief: np.ndarray) -> Decision:
        i, self._next = self._next, self._next + 1
        if i < len(self._actions):
            return Decision(self._actions[i], self.name, "the recorded action")
        return Decision(self._fp, self.name, "after the recording: follow the path")


def read_bag_runs(model: FactoredModel, path: str | Path, *, topics: Topics | None = None,
                  time: str = "header", setup: BagSetup | None = None) -> Runs:
    """The run in the rosbag2 at ``path``, through the replay's monitors: ``setup`` (a config
    and monitors) or, by default, those the run was recorded with (vigia's for a foreign bag)."""
    from vigia.ros import Topics, read_bag, replay

    flat = model.compile()
    recording = read_bag(path, topics=topics or Topics(), time=time)  # type: ignore[arg-type]
    recorded = [s.get("action", "FP") for s in recording.steps]
    unknown = sorted({a for a in recorded if a not in flat.actions})
    if unknown:
        raise LearnError(f"{path}:/vigia/step: action {unknown[0]!r} is not an action of "
                         f"{model.source}{did_you_mean(str(unknown[0]), flat.actions)}")
    config, monitors = setup if setup is not None else (None, None)
    result, _ = replay(recording, flat, config=config, monitors=monitors,
                       decisor=RecordedActions(flat, recorded))
    truth = {(s.get("action"), round(float(s.get("t_start", -1)), 3)): s.get("truth")
             for s in recording.steps}
    records: list[dict[str, Any]] = [{"kind": "run", "marginals": dict.fromkeys(
        (c.name for c in model.components), 0.0)}]
    for step in result.steps:
        records.append({"kind": "step", "action": step.action,
                        "observation": step.observation,
                        "truth": truth.get((step.action, round(step.t_start, 3)))})
    return from_records(model, records, f"{path}", [0] + [i + 1 for i in
                                                           range(len(result.steps))])


def read_runs(model: FactoredModel, paths: Sequence[str | Path], *, topics: Topics | None = None,
              time: str = "header", setup: BagSetup | None = None) -> Runs:
    """The runs of every trace (``.jsonl``) and bag (a folder, ``.mcap`` or ``.db3``) given;
    ``topics``, ``time`` and ``setup`` are for the bags (:func:`read_bag_runs`)."""
    parts = []
    for path in map(Path, paths):
        if not path.exists():
            raise LearnError(f"{path}: no such trace or bag")
        is_bag = path.is_dir() or path.suffix in (".mcap", ".db3")
        try:
            parts.append(read_bag_runs(model, path, topics=topics, time=time, setup=setup)
                         if is_bag else read_trace_runs(model, path))
        except LearnError:
            raise
        except VigiaError as error:  # a bag's or trace's own error, located
            message = str(error)
            raise LearnError(message if message.startswith(str(path)) else
                             f"{path}: {message}") from None
    if not parts:
        raise LearnError("no runs given: name trace files (.jsonl) or bags")
    return Runs.concatenate(parts)


def from_trajectories(model: FactoredModel, states: np.ndarray, actions: np.ndarray,
                      observations: np.ndarray, *, labeled: bool = False,
                      source: str = "<simulated>") -> Runs:
    """Runs of simulated trajectories (``states`` ``(E, L+1)``, ``actions`` and
    ``observations`` ``(E, L)``), each from the true start state; ``labeled``: every step's
    true state given as its label."""
    E, L = actions.shape
    S = model.num_states
    starts = np.zeros((E, S))
    starts[np.arange(E), states[:, 0]] = 1.0
    return Runs(actions.ravel().astype(np.int64), observations.ravel().astype(np.int64),
                np.arange(E + 1, dtype=np.int64) * L, starts,
                states[:, 1:].ravel().astype(np.int64) if labeled
                else np.full(E * L, -1, dtype=np.int64),
                np.eye(S), tuple(f"{source}[{e}]" for e in range(E)),
                tuple(f"{source}[{e}] step {t}" for e in range(E) for t in range(L)))
