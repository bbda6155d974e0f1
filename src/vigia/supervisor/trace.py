"""The record of a supervised run: one :class:`StepRecord` per POMDP step, sent to sinks.

A sink receives, in order, :meth:`Sink.begin` with the run's header, :meth:`Sink.step` after each
POMDP step, and :meth:`Sink.end` with the run's summary. :class:`JsonlTrace` writes the JSON-lines
trace (one object a line, ``"kind"`` one of ``run``, ``step``, ``end``), flushed after every line so
that a crash loses nothing already decided; the bag recorder (:mod:`vigia.ros`) and figures are
other sinks.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Protocol, TextIO

from vigia.core.telemetry import Telemetry
from vigia.errors import ParseError

if TYPE_CHECKING:
    from vigia.core.symptoms import Symptom


@dataclass(frozen=True, eq=False)
class StepRecord:
    """One POMDP step: the action that ran, what was observed, the belief after it, and the
    next action with the decisor's reason.

    ``samples`` (the telemetry received during the step) is for sinks that republish it; the JSON
    trace keeps only the last sample's summary and the count.
    """

    index: int
    t_start: float
    t_end: float
    action: str
    #: ``outcome`` (the action reported), ``period`` (an FP step's end), ``timeout``, ``finished``.
    ended_by: str
    outcome: frozenset[str]
    outcome_note: str
    symptoms: tuple[Symptom, ...]
    #: The joint observation's name in the model (``none``, ``EPM``, ``EPS_EPM``, ``BO`` ...).
    observation: str
    #: The most probable states, best first, with their probabilities.
    top_states: tuple[tuple[str, float], ...]
    #: ``P(component is true)`` for each state component.
    marginals: dict[str, float]
    next_action: str
    reason: str
    #: What went wrong and how it was handled: a monitor disabled, an impossible observation.
    events: tuple[str, ...] = ()
    samples: tuple[Telemetry, ...] = field(default=(), repr=False)
    #: The stack behavior the adapter ran in place of ``action`` (a baseline's Nav2 ``spin``,
    #: ``wait``, ...); ``None`` when it ran ``action`` itself.
    command: str | None = None
    #: The components truly active after the step, where the adapter knows them (the bench
    #: does; :meth:`~vigia.supervisor.adapter.ReportsTruth.truth`); ``None`` on a real robot.
    truth: frozenset[str] | None = None

    def as_json(self) -> dict[str, object]:
        out: dict[str, object] = {
            "kind": "step",
            "index": self.index,
            "t_start": self.t_start,  # exact, as the replay of a recording needs them
            "t_end": self.t_end,
            "action": self.action,
            **({"command": self.command} if self.command is not None else {}),
            "ended_by": self.ended_by,
            "outcome": sorted(self.outcome),
            "outcome_note": self.outcome_note,
            "symptoms": [s.as_json() for s in self.symptoms],
            "observation": self.observation,
            "top_states": [[name, round(p, 6)] for name, p in self.top_states],
            "marginals": {k: round(p, 6) for k, p in self.marginals.items()},
            "next_action": self.next_action,
            "reason": self.reason,
            "events": list(self.events),
            "telemetry": {
                "samples": len(self.samples),
                "last": self.samples[-1].summary() if self.samples else None,
            },
        }
        if self.truth is not None:
            out["truth"] = sorted(self.truth)
        return out


class Sink(Protocol):
    """A consumer of a run's records (trace file, bag recorder, live figure)."""

    def begin(self, header: dict[str, object]) -> None:
        """Called once before the first step, with the run's settings and first decision."""
        ...

    def step(self, record: StepRecord) -> None:
        """Called after every POMDP step."""
        ...

    def end(self, summary: dict[str, object]) -> None:
        """Called once when the run stops, for whatever reason; release resources here."""
        ...


class JsonlTrace:
    """Writes the run as JSON lines to ``path`` (or an open text stream), flushed every line."""

    def __init__(self, target: str | Path | TextIO) -> None:
        if isinstance(target, str | Path):
            Path(target).parent.mkdir(parents=True, exist_ok=True)
            self._stream: TextIO = open(target, "w", encoding="utf-8")  # noqa: SIM115
            self._owned = True
        else:
            self._stream, self._owned = target, False

    def _write(self, obj: dict[str, object]) -> None:
        self._stream.write(json.dumps(obj, allow_nan=False) + "\n")
        self._stream.flush()

    def begin(self, header: dict[str, object]) -> None:
        self._write({"kind": "run", **header})

    def step(self, record: StepRecord) -> None:
        self._write(record.as_json())

    def end(self, summary: dict[str, object]) -> None:
        self._write({"kind": "end", **summary})
        if self._owned:
            self._stream.close()


def read_trace(path: str | Path) -> list[dict[str, object]]:
    """The records of a JSON-lines trace, in order. A last line cut by a crash is left out; any
    other line that is not JSON is a :class:`~vigia.errors.ParseError` (the file was damaged)."""
    lines = Path(path).read_text(encoding="utf-8").splitlines()
    records = []
    for number, line in enumerate(lines, 1):
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError as error:
            if number == len(lines):
                break
            raise ParseError(str(path), number, error.colno, repr(line[error.pos:][:20]),
                             "one JSON object a line", "the trace was damaged after it was "
                             "written; only its last line can be cut by a crash") from None
    return records
