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

from vigia.core.io import parse_json, read_text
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


#: Per kind of record, the keys it must have (``True``) or may have, with their JSON types (a
#: float key takes an int too). Keys not listed (``truth``, what later versions add) are kept
#: unchecked; every number is finite (:func:`vigia.core.io.parse_json`).
SCHEMA: dict[str, dict[str, tuple[tuple[type, ...], bool]]] = {
    "run": {"t_start": ((float, int), False), "marginals": ((dict,), False),
            "monitors": ((list,), False), "config": ((dict,), False),
            "first_action": ((str,), False)},
    "step": {"action": ((str,), True), "observation": ((str,), True),
             "index": ((int,), False), "t_start": ((float, int), False),
             "t_end": ((float, int), False), "ended_by": ((str,), False),
             "outcome": ((list,), False), "top_states": ((list,), False),
             "marginals": ((dict,), False), "next_action": ((str,), False),
             "reason": ((str,), False)},
    "end": {"reason": ((str,), False), "t_end": ((float, int), False)},
}


def read_trace(path: str | Path) -> list[dict[str, object]]:
    """The records of a JSON-lines trace, in order, each checked against :data:`SCHEMA`. A last
    line cut by a crash is left out; any other line that is not a record is a
    :class:`~vigia.errors.ParseError` (the file was damaged)."""
    source = str(path)
    text = read_text(path, what="trace", hint="vigia run --trace FILE writes one")
    lines = text.splitlines()
    records = []
    for number, line in enumerate(lines, 1):
        try:
            record = parse_json(line, f"{source}:{number}")
        except ParseError as error:
            if number == len(lines) and not text.endswith("\n"):
                break
            raise ParseError(source, number, error.col, error.found, "one JSON object a line",
                             "the trace was damaged after it was written; only its last line "
                             "can be cut by a crash") from None
        records.append(_checked_record(record, source, number))
    return records


def _checked_record(record: object, source: str, line: int) -> dict[str, object]:
    kind = record.get("kind") if isinstance(record, dict) else type(record).__name__
    if not isinstance(record, dict) or not isinstance(kind, str) or kind not in SCHEMA:
        # A kind that is no string (an object, a list) is named by its type: its text may be
        # the rest of a damaged line.
        named = kind if isinstance(kind, str | None) else type(kind).__name__
        raise ParseError(source, line, 1, f"a record of kind {named!r}",
                         f"an object with \"kind\" one of {', '.join(SCHEMA)}")
    for key, (types, required) in SCHEMA[str(record["kind"])].items():
        if key not in record and not required:
            continue
        value = record.get(key)
        if not isinstance(value, types) or isinstance(value, bool):
            found = f"{key}: {value!r}" if key in record else f"no {key!r}"
            kind = str(record["kind"])
            raise ParseError(source, line, 1, found, f"{'an' if kind[0] in 'aeiou' else 'a'} "
                             f"{kind} record with {key!r} a "
                             f"{' or '.join(t.__name__ for t in types)}")
    return record
