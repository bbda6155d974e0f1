"""Alpha-vector policy files: pomdp-solve's ``.alpha`` (read and write) and SARSOP's ``.policy``.

A ``.alpha`` file holds, for each vector, a line with the action index, a line with the ``|S|``
values and a blank line. Values are written with Python's shortest round-trip ``repr``, so reading
a written file gives back exactly the same numbers. SARSOP's ``.policy`` is XML: an
``<AlphaVector vectorLength=.. numObsValue=.. numVectors=..>`` holding ``<Vector action=..
obsValue=..>v0 v1 ...</Vector>`` or ``<SparseVector ...><Entry>i v</Entry>...</SparseVector>``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from itertools import groupby
from pathlib import Path

import numpy as np

from vigia.core.alpha import AlphaVectors
from vigia.core.io import Budget, Cost, XmlParser, parse_xml, read_bytes, read_text
from vigia.errors import ParseError
from vigia.formats._files import write_text
from vigia.formats.lexer import LARGEST, Token, tokenize

_INDEX = re.compile(r"\+?\d+")
#: The largest action index a policy file may name (an int32: no model has more actions).
MAX_ACTION = 2**31 - 1
#: A value of a .policy's vectors while read: the float, its share of the vector list and the
#: sparse vector made dense (bytes; CPU seconds), from benchmarks/bench_budget.py.
_VALUE = (16, 0.05e-6)


def dump_alpha(alpha: AlphaVectors) -> str:
    """The ``.alpha`` text of ``alpha``; :func:`parse_alpha` reads it back exactly."""
    return "".join(
        f"{a}\n{' '.join(repr(float(v)) for v in vector)}\n\n"
        for a, vector in zip(alpha.actions, alpha.vectors, strict=True)
    )


def write_alpha(alpha: AlphaVectors, path: str | Path) -> None:
    """Write ``alpha`` to ``path`` as :func:`dump_alpha` does."""
    write_text(path, dump_alpha(alpha))


def parse_alpha(text: str, source: str = "<string>") -> AlphaVectors:
    """Read pomdp-solve ``.alpha`` text: alternate lines of an action index and the values."""
    lines = [list(group) for _, group in groupby(tokenize(text), key=lambda t: t.line)]
    if not lines:
        raise ParseError(source, 1, 1, "no alpha vectors", "an action index",
                         "a .alpha file has, per vector, an action line and a values line")
    actions, vectors = [], []
    for i in range(0, len(lines), 2):
        head, values = lines[i], lines[i + 1] if i + 1 < len(lines) else None
        if len(head) != 1 or not _INDEX.fullmatch(head[0].text):
            bad = head[0] if not _INDEX.fullmatch(head[0].text) else head[1]
            raise _error(source, bad, "an action index (one non-negative integer on its line)")
        if values is None:
            raise ParseError(source, head[0].line + 1, 1, "the end of the file",
                             f"the values of the vector for action {head[0].text}")
        if int(head[0].text) > MAX_ACTION:
            raise _error(source, head[0], f"an action index of at most {MAX_ACTION}")
        for token in values:
            if not token.is_number:
                raise _error(source, token, "a number")
            if not abs(float(token.text)) <= LARGEST:
                raise _error(source, token, f"a value of magnitude at most {LARGEST:g}")
        if vectors and len(values) != len(vectors[0]):
            raise _error(source, values[0], f"{len(vectors[0])} values like the first vector",
                         found=f"{len(values)} values")
        actions.append(int(head[0].text))
        vectors.append([float(t.text) for t in values])
    return AlphaVectors(np.array(actions, dtype=np.int64), np.array(vectors))


def read_alpha(path: str | Path) -> AlphaVectors:
    """Read a ``.alpha`` file; bytes that are no UTF-8 are a located :class:`ParseError`."""
    return parse_alpha(read_text(path, what="policy", hint="write one with vigia solve MODEL -o "
                                 "FILE.alpha"), str(path))


def _error(source: str, token: Token, expected: str, found: str | None = None) -> ParseError:
    return ParseError(source, token.line, token.col, found or token.describe(), expected)


@dataclass
class _Vector:
    action: int
    line: int
    col: int
    sparse: bool
    text: list[str] = field(default_factory=list)
    entries: list[tuple[int, float]] = field(default_factory=list)


class _PolicyReader:
    """Collects SARSOP ``.policy`` vectors with expat, which knows the line of every element."""

    def __init__(self, source: str, budget: Budget | None = None) -> None:
        self.source = source
        self.budget = budget or Budget.default()
        self.parser: XmlParser | None = None
        self.header: dict[str, int] | None = None
        self.header_at = (1, 1)
        self.vectors: list[_Vector] = []
        self.current: _Vector | None = None
        self.entry: list[str] | None = None

    def attach(self, parser: XmlParser) -> None:
        self.parser = parser

    def where(self) -> tuple[int, int]:
        assert self.parser is not None
        return self.parser.CurrentLineNumber, self.parser.CurrentColumnNumber + 1

    def fail(self, found: str, expected: str, hint: str | None = None) -> ParseError:
        line, col = self.where()
        return ParseError(self.source, line, col, found, expected, hint)

    def integer(self, attrs: dict[str, str], name: str, tag: str, most: int = MAX_ACTION) -> int:
        value = attrs.get(name)
        if value is None or not _INDEX.fullmatch(value.strip()):
            found = f"{name}={value!r}" if value is not None else f"no {name} attribute"
            raise self.fail(found, f"<{tag}> with a non-negative integer {name}")
        if int(value) > most:
            raise self.fail(f"{name}={value.strip()}", f"<{tag}> with {name} at most {most}")
        return int(value)

    def start(self, tag: str, attrs: dict[str, str]) -> None:
        if tag == "AlphaVector":
            self.header = {k: self.integer(attrs, k, tag)
                           for k in ("vectorLength", "numObsValue", "numVectors")}
            self.header_at = self.where()
            vectors, length = self.header["numVectors"], self.header["vectorLength"]
            self.budget.check(self.source, f"{vectors} vectors of {length} values",
                              [Cost("values", vectors * length, *_VALUE)])
            if self.header["numObsValue"] != 1:
                raise self.fail(f"numObsValue={self.header['numObsValue']}", "numObsValue=1",
                                "this is a factored (MOMDP) policy; vigia reads the policies "
                                "SARSOP writes for flat .pomdp models")
        elif tag in ("Vector", "SparseVector"):
            if self.header is None:
                raise self.fail(f"<{tag}> outside <AlphaVector>", "<AlphaVector ...> first")
            line, col = self.where()
            self.current = _Vector(self.integer(attrs, "action", tag), line, col,
                                   tag == "SparseVector")
        elif tag == "Entry":
            if self.current is None:
                raise self.fail("<Entry> outside a vector", "<Entry> inside <SparseVector>")
            self.current.sparse = True
            self.entry = []

    def characters(self, data: str) -> None:
        if self.entry is not None:
            self.entry.append(data)
        elif self.current is not None:
            self.current.text.append(data)

    def end(self, tag: str) -> None:
        if tag == "Entry" and self.current is not None and self.entry is not None:
            parts = "".join(self.entry).split()
            if (len(parts) != 2 or not _INDEX.fullmatch(parts[0])
                    or not Token(parts[1], 0, 0).is_number):
                raise self.fail(repr(" ".join(parts)), "<Entry>INDEX VALUE</Entry>")
            if not abs(float(parts[1])) <= LARGEST:
                raise self.fail(repr(parts[1]), f"a value of magnitude at most {LARGEST:g}")
            self.current.entries.append((int(parts[0]), float(parts[1])))
            self.entry = None
        elif tag in ("Vector", "SparseVector") and self.current is not None:
            self.vectors.append(self.current)
            self.current = None

    def values(self, vector: _Vector, length: int) -> np.ndarray:
        def fail(found: str, expected: str) -> ParseError:
            return ParseError(self.source, vector.line, vector.col, found, expected)

        if vector.sparse:
            out = np.zeros(length)
            for i, v in vector.entries:
                if i >= length:
                    raise fail(f"entry index {i}", f"an index below vectorLength={length}")
                out[i] = v
            return out
        words = "".join(vector.text).split()
        bad = [w for w in words if not Token(w, 0, 0).is_number]
        if bad:
            raise fail(repr(bad[0]), "a number")
        values = np.array([float(w) for w in words])
        if not (np.abs(values) <= LARGEST).all():
            big = words[int(np.flatnonzero(~(np.abs(values) <= LARGEST))[0])]
            raise fail(repr(big), f"values of magnitude at most {LARGEST:g}")
        if len(words) != length:
            raise fail(f"{len(words)} values", f"vectorLength={length} values")
        return values

    def read(self, data: str | bytes) -> AlphaVectors:
        parse_xml(data.encode() if isinstance(data, str) else data, self.source, self.start,
                  self.end, self.characters, self.attach)
        if self.header is None:
            raise ParseError(self.source, 1, 1, "no <AlphaVector> element",
                             "a SARSOP .policy file", "pomdpsol writes it with --output")
        if len(self.vectors) != self.header["numVectors"] or not self.vectors:
            line, col = self.header_at
            raise ParseError(self.source, line, col, f"{len(self.vectors)} vectors",
                             f"numVectors={self.header['numVectors']} (and at least one)")
        length = self.header["vectorLength"]
        return AlphaVectors(np.array([v.action for v in self.vectors], dtype=np.int64),
                            np.array([self.values(v, length) for v in self.vectors]))


def parse_sarsop_policy(text: str | bytes, source: str = "<string>") -> AlphaVectors:
    """Read the XML of a SARSOP ``.policy`` file (dense or sparse vectors)."""
    return _PolicyReader(source).read(text)


def read_sarsop_policy(path: str | Path) -> AlphaVectors:
    """Read a SARSOP ``.policy`` file (see :func:`parse_sarsop_policy`)."""
    return parse_sarsop_policy(read_bytes(path, what="policy", hint="pomdpsol writes it with "
                                          "--output"), str(path))
