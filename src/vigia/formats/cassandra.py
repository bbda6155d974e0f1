"""Cassandra's .POMDP format, read as pomdp-solve reads it, written so that it and SARSOP read it.

The reader takes pomdp-solve's whole grammar: preamble lines in any order, counts or names, every
``start`` form, T, O and R at every level (entry, row, matrix), ``uniform``, ``identity``,
``reset``, ``*`` anywhere, numeric indices where names are declared, ``values: cost``. The last
entry for a number wins. Rows within :data:`~vigia.model.ROW_TOLERANCE` of 1 are renormalized (as
pomdp-solve accepts them), others are a :class:`~vigia.errors.ModelError`; bad syntax is a
:class:`~vigia.errors.ParseError` at ``FILE:LINE:COL``.

How: the preamble (everything before the first ``T``, ``O`` or ``R``) is parsed token by token. In
the body, each line that is one whole ``T``/``O``/``R`` entry with known names and plain numbers
(nearly every line of a large file) is matched by one regular expression per chunk of lines and
converted in bulk, and so is each line that is one whole T or O row; every other line goes through
the token parser, which has the last word on errors. Each entry keeps its place (line, statement
within the line), so the order is exact; a fast line inside a statement of the token parser reads
to it as the ``T``, ``O`` or ``R`` it starts with, which ends that statement as it would anyway.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from functools import partial
from itertools import chain, pairwise, repeat
from operator import itemgetter
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from vigia.core.io import Budget, Cost, read_text
from vigia.errors import ModelError, ParseError, did_you_mean
from vigia.formats._files import write_text
from vigia.formats.lexer import (
    LARGEST,
    LARGEST_HINT,
    Cursor,
    Token,
    normalize_newlines,
    tokenize,
    tokenize_line,
)
from vigia.model.pomdp import (
    DENSE_LIMIT,
    POMDP,
    ROW_TOLERANCE,
    WILDCARD,
    Matrix,
    RewardRules,
    Storage,
    check_consistency,
    choose_storage,
)

#: The reserved words of pomdp-solve's scanner; none of them can be a name.
RESERVED = frozenset({
    "discount", "values", "states", "actions", "observations", "T", "O", "R", "uniform",
    "identity", "reward", "cost", "start", "include", "exclude", "reset",
})
#: A name as pomdp-solve's scanner reads one: a letter, then letters, digits, ``_`` or ``-``.
NAME = re.compile(r"[A-Za-z][A-Za-z0-9_\-]*")
#: Rows this close to 1 are kept exactly as written; further off (up to ROW_TOLERANCE) they are
#: renormalized. Renormalized rows land within this, so reading a written model changes nothing.
EXACT_TOLERANCE = 1e-9

_INDEX = re.compile(r"[0-9]+")
_UNSIGNED = r"[0-9]+(?:\.[0-9]*)?(?:[eE][+-]?[0-9]+)?"
_ID = r"[ \t]*([^\s:]+)[ \t]*"
# One match per line: a whole T/O entry (groups 1-5), a whole R entry (6-10), or any other line.
_FAST_LINE = re.compile(
    rf"^(?:[ \t]*([TO])[ \t]*:{_ID}:{_ID}:{_ID}[ \t]({_UNSIGNED})[ \t]*"
    rf"|[ \t]*R[ \t]*:{_ID}:{_ID}:{_ID}:{_ID}[ \t]([+-]?{_UNSIGNED})[ \t]*"
    r"|.*)$",
    re.M,
)
# A whole T or O row on one line: kind, action, state, the numbers.
_FAST_ROW = re.compile(rf"[ \t]*([TO])[ \t]*:{_ID}:{_ID}((?:[ \t]+{_UNSIGNED})+)[ \t]*")
_FIRST_BODY_TOKEN = re.compile(r"(?<![^\s:])[TOR](?![^\s:])")
_COMMENT = re.compile(r"#[^\n]*")
_NEXT_CHAR = re.compile(r"\s*(\S)")
# Runs of numbers joined by single spaces: probabilities (no sign but +) and numbers.
_PROBABILITIES = re.compile(rf"\+?{_UNSIGNED}(?: \+?{_UNSIGNED})*")
_NUMBERS = re.compile(rf"[+-]?{_UNSIGNED}(?: [+-]?{_UNSIGNED})*")
_CHUNK = 1 << 20
_MISSING = -2
# What declared sizes cost, charged to the budget before anything is allocated: (bytes of peak
# memory under tracemalloc, CPU seconds) per item, measured with benchmarks/bench_budget.py
# (which prints them beside these numbers) and rounded up.
#: A name made for a count (``states: 20000000``): the str, its place in the tuple and index.
_NAME = (180, 1.2e-6)
#: A state beyond its name: start belief, row pointers, row sums and checks of T and O.
_STATE = (300, 3.5e-6)
#: A state for each action (the rows of T and O of one more action).
_STATE_ACTION = (64, 1.0e-6)
#: An action: its two sparse matrices, their checks and its reward row.
_ACTION = (1024, 1.5e-3)
#: An observation: its name's share, and a column of O.
_OBSERVATION = (380, 12e-6)
_PER = {"state": _STATE, "action": _ACTION, "observation": _OBSERVATION}
#: An expanded T or O entry while the reader sorts them (indices, value, order, the sort).
_ENTRY = (180, 0.5e-6)
# Where the fast line's groups are: (group index, kind) for each name, the value right after.
_T_FIELDS = ((1, "action"), (2, "state"), (3, "state"))
_O_FIELDS = ((1, "action"), (2, "state"), (3, "observation"))
_R_FIELDS = ((5, "action"), (6, "state"), (7, "state"), (8, "observation"))
_PREAMBLE_WORDS = ("discount", "values", "states", "actions", "observations", "start")
_KINDS = {"states": "state", "actions": "action", "observations": "observation"}


def read_pomdp(path: str | Path, *, storage: Storage = "auto",
               memory_budget: int | None = None) -> POMDP:
    """Read a .POMDP file; see :func:`parse_pomdp`."""
    budget = Budget.default(memory_budget)
    text = read_text(path, what="model", budget=budget, decode_hint="is this a .POMDP file?")
    return parse_pomdp(text, str(path), storage=storage, memory_budget=budget.bytes)


def parse_pomdp(text: str, source: str = "<string>", *, storage: Storage = "auto",
                memory_budget: int | None = None) -> POMDP:
    """The model ``text`` states, with T and O stored as ``storage`` says.

    Sizes are checked against ``memory_budget`` bytes (default :func:`default_memory_budget`)
    right after the preamble, before anything large is allocated.
    """
    budget = Budget.default(memory_budget)
    clean = _COMMENT.sub("", normalize_newlines(text))
    first = _FIRST_BODY_TOKEN.search(clean)
    split = first.start() if first else len(clean)
    end = _end_token(first)
    tokens = [*tokenize(clean[:split]), *([end] if end else [])]
    after = _NEXT_CHAR.match(clean, split + 1)
    stray = end if end and not (after and after.group(1) == ":") else None  # 'T' as a name
    head = _Preamble.parse(Cursor(tokens, source, clean), end, budget, _reserved_hint(stray))
    _check_budget(head, storage, budget, source)
    body = _Body(head, source, clean, budget)
    if first:
        line_start = clean.rfind("\n", 0, split) + 1
        body.read(" " * (split - line_start) + clean[split:],
                  clean.count("\n", 0, split) + 1)
    A, S, Z = head.num("action"), head.num("state"), head.num("observation")
    T = body.T.build((A, S, S), storage, head, "state")
    O = body.O.build((A, S, Z), storage, head, "next state")
    rules = body.rules.build()
    if head.cost:
        rules = RewardRules(rules.action, rules.state, rules.next_state, rules.observation,
                            -rules.value)
    return POMDP(head.names["state"], head.names["action"], head.names["observation"],
                 head.discount, head.start, T, O, rules, source)


def _check_budget(head: _Preamble, storage: Storage, budget: Budget, source: str) -> None:
    S, A, Z = head.num("state"), head.num("action"), head.num("observation")
    needed = 8 * (A * S + S)  # R and the start belief
    for cols in (S, Z):
        dense = 8 * S * cols
        sparse_floor = 12 * S + 8 * (S + 1)  # one number per row, and the row pointers
        use_dense = storage == "dense" or (storage == "auto" and S * cols <= DENSE_LIMIT)
        needed += A * (dense if use_dense else sparse_floor)
    budget.check(source, f"{S} states, {A} actions and {Z} observations with {storage} storage",
                 [Cost("bytes of T, O and R", needed, 1), Cost("states", S, *_STATE),
                  Cost("state-actions", S * A, *_STATE_ACTION), Cost("actions", A, *_ACTION),
                  Cost("observations", Z, *_OBSERVATION)],
                 "read with storage='sparse'" if storage == "dense" else "")


@dataclass
class _Preamble:
    """What comes before the first T, O or R: sizes and names, discount, values, start."""

    discount: float = 0.0
    cost: bool = False
    names: dict[str, tuple[str, ...]] = field(default_factory=dict)
    index: dict[str, dict[str, int]] = field(default_factory=dict)
    start: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def num(self, kind: str) -> int:
        return len(self.names[kind])

    @staticmethod
    def parse(cur: Cursor, end: Token | None, budget: Budget, end_hint: str | None
              ) -> _Preamble:
        """The preamble from ``cur``, whose last token is ``end``, the first T, O or R (if any);
        a count whose names alone would pass ``budget`` bytes is refused before they are made.
        ``end_hint`` says what is wrong with ``end`` if the preamble is short there."""
        head = _Preamble()
        seen: dict[str, Token] = {}
        while cur.peek() not in (None, end):
            token = cur.next("a preamble line")
            word = token.text
            if word not in _PREAMBLE_WORDS:
                raise cur.error(token, "a preamble line (discount:, values:, states:, actions:, "
                                "observations:, start:)",
                                _reserved_hint(token) or _keyword_hint(word))
            if word in seen:
                first = seen[word]
                raise cur.error(token, f"one '{word}' line",
                                f"'{word}' is already given at line {first.line}")
            seen[word] = token
            if word == "start":
                head._start(cur, token)
                continue
            cur.expect(":")
            if word == "discount":
                head.discount = _discount(cur)
            elif word == "values":
                kind = cur.next("'reward' or 'cost'")
                if kind.text not in ("reward", "cost"):
                    raise cur.error(kind, "'reward' or 'cost'")
                head.cost = kind.text == "cost"
            else:
                head._declare(cur, _KINDS[word], budget)
        for word in ("discount", "states", "actions", "observations"):
            if word not in seen:
                raise cur.error(end, f"the '{word}:' line of the preamble",
                                end_hint or "the preamble declares discount, states, actions "
                                "and observations before any T, O or R")
        if "start" not in seen:
            head.start = np.full(head.num("state"), 1.0 / head.num("state"))
        return head

    def _declare(self, cur: Cursor, kind: str, budget: Budget) -> None:
        first = cur.next(f"a number of {kind}s or their names")
        if _INDEX.fullmatch(first.text):
            count = int(first.text)
            if count < 1:
                raise cur.error(first, f"a positive number of {kind}s")
            # before naming them: the names and what each will cost in the model
            budget.check(cur.source, f"{count} {kind}s", [
                Cost(f"{kind} names", count, *_NAME), Cost(f"{kind}s", count, *_PER[kind])])
            names = tuple(str(i) for i in range(count))
        else:
            cur.i -= 1
            names = tuple(t.text for t in self._names(cur, kind))
        self.names[kind] = names
        self.index[kind] = {n: i for i, n in enumerate(names)}

    def _names(self, cur: Cursor, kind: str) -> list[Token]:
        found: list[Token] = []
        where: dict[str, Token] = {}
        while (token := cur.peek()) is not None and token.text not in RESERVED:
            cur.i += 1
            if not NAME.fullmatch(token.text):
                hint = None
                if token.text == ":" and found:
                    hint = _keyword_hint(found[-1].text)
                elif token.text[0].isdigit():
                    hint = "a name starts with a letter; to declare a count, write it alone"
                raise cur.error(token, f"a {kind} name",
                                hint or "a name is a letter, then letters, digits, '_' or '-'")
            if token.text in where:
                raise cur.error(token, f"a new {kind} name",
                                f"{token.text!r} is already declared at line "
                                f"{where[token.text].line}")
            where[token.text] = token
            found.append(token)
        if not found:
            raise cur.error(token, f"a number of {kind}s or their names",
                            _reserved_hint(token) if token is not None else None)
        return found

    def _start(self, cur: Cursor, keyword: Token) -> None:
        if "state" not in self.names:
            raise cur.error(keyword, "'states:' before 'start'")
        S = self.num("state")
        mode = cur.next("':', 'include' or 'exclude'")
        if mode.text in ("include", "exclude"):
            cur.expect(":")
            chosen = np.zeros(S, dtype=bool)
            listed = 0
            while (token := cur.peek()) is not None and token.text not in RESERVED:
                s = self.id(cur, "state")
                chosen[slice(None) if s == WILDCARD else s] = True
                listed += 1
            if not listed:
                raise cur.error(token, "a list of states")
            if mode.text == "exclude":
                chosen = ~chosen
            if not chosen.any():
                raise cur.error(mode, "a start belief with some state left",
                                "'start exclude:' leaves no state")
            self.start = chosen / chosen.sum()
            return
        if mode.text != ":":
            raise cur.error(mode, "':', 'include' or 'exclude'")
        token = cur.peek()
        if token is not None and token.text == "uniform":
            cur.i += 1
            self.start = np.full(S, 1.0 / S)
        elif token is not None and NAME.fullmatch(token.text) and token.text not in RESERVED:
            self.start = np.zeros(S)
            self.start[self.id(cur, "state")] = 1.0
        else:
            self.start = _normalized(_probabilities(cur, S, "the start belief"), cur, keyword,
                                     "the start belief")

    def id(self, cur: Cursor, kind: str) -> int:
        """A state, action or observation: a declared name, an index, or ``*``."""
        token = cur.next(f"a {kind} (a name, an index or *)")
        text = token.text
        if text == "*":
            return WILDCARD
        count = len(self.names[kind])
        if _INDEX.fullmatch(text):
            if int(text) < count:
                return int(text)
            raise cur.error(token, f"a {kind} index from 0 to {count - 1}")
        found = self.index[kind].get(text)
        if found is not None:
            return found
        if text in RESERVED or not NAME.fullmatch(text):
            raise cur.error(token, f"a {kind} (a name, an index or *)", _reserved_hint(token))
        names = self.names[kind]
        shown = ", ".join(names[:8]) + (", ..." if count > 8 else "")
        raise ParseError(cur.source, token.line, token.col, f"unknown {kind} {text!r}",
                         f"one of the {count} declared {kind}s",
                         f"declared: {shown}{did_you_mean(text, names)}")


def _end_token(body_token: re.Match[str] | None) -> Token | None:
    """The token the preamble ends at (the first T, O or R); None when the file has none."""
    if body_token is None:
        return None
    text = body_token.string
    line = text.count("\n", 0, body_token.start()) + 1
    col = body_token.start() - (text.rfind("\n", 0, body_token.start()) + 1) + 1
    return Token(body_token.group(), line, col)


def _keyword_hint(word: str) -> str | None:
    close = did_you_mean(word, (*_PREAMBLE_WORDS, "T", "O", "R"))
    return f"not a keyword{close}" if close else None


def _reserved_hint(token: Token | None) -> str | None:
    if token is not None and token.text in RESERVED:
        return f"{token.text!r} is a reserved word of the format and cannot be a name"
    return None


def _discount(cur: Cursor) -> float:
    token = cur.next("a discount from 0 to 1")
    if not token.is_number or not 0.0 <= float(token.text) <= 1.0:
        raise cur.error(token, "a discount from 0 to 1")
    return float(token.text)


def _bulk(cur: Cursor, n: int, number: re.Pattern[str]) -> np.ndarray | None:
    """The next ``n`` tokens as numbers when they all are (``number`` says which), else None."""
    texts = [t.text for t in cur.tokens[cur.i:cur.i + n]]
    if len(texts) < n or not number.fullmatch(" ".join(texts)):
        return None
    values = np.array(list(map(float, texts)))
    if not (np.abs(values) <= LARGEST).all():
        return None  # one by one, to say which
    cur.i += n
    return values


def _probabilities(cur: Cursor, n: int, what: str) -> np.ndarray:
    """Exactly ``n`` probabilities (unsigned numbers) for ``what``."""
    return _read_numbers(cur, n, what, signed=False)


def _numbers(cur: Cursor, n: int, what: str) -> np.ndarray:
    """Exactly ``n`` numbers for ``what``, signs allowed (also apart: ``- 4``)."""
    return _read_numbers(cur, n, what, signed=True)


def _read_numbers(cur: Cursor, n: int, what: str, *, signed: bool) -> np.ndarray:
    """In bulk when every token is a plain number, else one by one with a located error."""
    out = _bulk(cur, n, _NUMBERS if signed else _PROBABILITIES)
    if out is None:
        thing = "number" if signed else "probability"
        out = np.array([_one_number(cur, _nth(thing, k, n, what), signed) for k in range(n)])
    _no_more_numbers(cur, n, what)
    return out


def _one_number(cur: Cursor, expected: str, signed: bool) -> float:
    token = cur.next(expected)
    sign = 1.0
    if signed and token.text in ("-", "+"):
        sign = -1.0 if token.text == "-" else 1.0
        token = cur.next(expected)
        if token.text[0] in "+-":
            raise cur.error(token, expected)
    if not token.is_number:
        raise cur.error(token, expected)
    if not signed and token.text[0] == "-":
        raise cur.error(token, "a probability from 0 to 1", "probabilities are not negative")
    if not abs(float(token.text)) <= LARGEST:
        raise cur.error(token, f"a number of magnitude at most {LARGEST:g}", LARGEST_HINT)
    return sign * float(token.text)


def _nth(thing: str, k: int, n: int, what: str) -> str:
    return f"a {thing} for {what}" if n == 1 else f"{thing} {k + 1} of {n} for {what}"


def _no_more_numbers(cur: Cursor, n: int, what: str) -> None:
    token = cur.peek()
    if token is not None and token.is_number:
        raise cur.error(token, "T, O, R or the end of the file",
                        f"{what} takes {n} number{'s' if n > 1 else ''}; this one is extra")


def _normalized(p: np.ndarray, cur: Cursor, at: Token, what: str) -> np.ndarray:
    total = float(p.sum())
    if abs(total - 1.0) > ROW_TOLERANCE:
        raise cur.error(at, f"{what} summing to 1 (within {ROW_TOLERANCE:g})",
                        f"its {p.size} numbers sum to {total:.9g}")
    return p / total if abs(total - 1.0) > EXACT_TOLERANCE else p


def _columns(indices: tuple[np.ndarray | int, ...], v: np.ndarray,
             line: np.ndarray | int, seq: np.ndarray | int) -> tuple[np.ndarray, ...]:
    """Entries as flat columns, scalars broadcast: the indices, the values, their places."""
    arrays = np.broadcast_arrays(*(np.asarray(x, np.int64) for x in (*indices, line, seq)),
                                 np.asarray(v, np.float64))
    *ints, value = (np.ravel(x) for x in arrays)
    return (*ints[:-2], value, *ints[-2:])


class _Table:
    """The T or O entries of a file, wildcards unexpanded, with whole-matrix sets that clear."""

    def __init__(self, kind: str, source: str, budget: Budget) -> None:
        self.kind, self.source, self.budget = kind, source, budget
        self.pending = 0
        self.single: list[tuple[int, int, int, float, int, int]] = []
        self.chunks: list[tuple[np.ndarray, ...]] = []
        self.clears: list[tuple[int, int, int]] = []

    def charge(self, entries: int, *, pending: bool = True) -> None:
        """Refuse ``entries`` entries past the budget: ``pending`` ones (whole-matrix
        ``uniform``, before they are made) add up; else the expansion of them all."""
        if pending:
            self.pending += entries
            entries = self.pending
        self.budget.check(self.source, f"expanding the {self.kind} entries to {entries:,} numbers",
                          [Cost(f"{self.kind} entries", entries, *_ENTRY)])

    def entry(self, a: int, r: int, c: int, v: float, line: int, seq: int) -> None:
        self.single.append((a, r, c, v, line, seq))

    def block(self, a: np.ndarray | int, r: np.ndarray | int, c: np.ndarray | int,
              v: np.ndarray, line: np.ndarray | int, seq: np.ndarray | int) -> None:
        self.chunks.append(_columns((a, r, c), v, line, seq))

    def clear(self, a: int, line: int, seq: int) -> None:
        """A whole-matrix statement for action ``a`` (or all): earlier entries no longer count."""
        self.clears.append((a, line, seq))

    def _gathered(self) -> tuple[np.ndarray, ...]:
        parts = list(self.chunks)
        if self.single:
            table = np.array(self.single, dtype=np.float64)
            ints = table.astype(np.int64)
            parts.append((ints[:, 0], ints[:, 1], ints[:, 2], table[:, 3], ints[:, 4],
                          ints[:, 5]))
        if not parts:
            return tuple(np.zeros(0, np.int64) for _ in range(6))
        return tuple(np.concatenate(col) for col in zip(*parts, strict=True))

    def build(self, shape: tuple[int, int, int], storage: Storage, head: _Preamble,
              row_kind: str) -> tuple[Matrix, ...]:
        """One matrix per action, the last entry winning, rows checked and renormalized."""
        A, R, C = shape
        a, r, c, v, line, seq = self._gathered()
        whole = (r == WILDCARD) & (c == WILDCARD)
        clears = self.clears + list(zip(a[whole].tolist(), line[whole].tolist(),
                                        seq[whole].tolist(), strict=True))
        keep = ~whole | (v != 0)
        a, r, c, v, line, seq = (x[keep] for x in (a, r, c, v, line, seq))
        a, r, c, v, line, seq = self._expand((A, R, C), a, r, c, v, line, seq)
        span = int(max(seq.max(initial=0), max((s for *_, s in clears), default=0))) + 1
        order = line * span + seq
        cut = np.full(A, -1, dtype=np.int64)
        for ca, cline, cseq in clears:
            where = slice(None) if ca == WILDCARD else ca
            cut[where] = np.maximum(cut[where], cline * span + cseq)
        alive = order >= cut[a]
        a, r, c, v, line, order = (x[alive] for x in (a, r, c, v, line, order))
        cell = (a * R + r) * C + c
        by_cell = np.lexsort((order, cell))
        cell = cell[by_cell]
        final = np.ones(cell.size, dtype=bool)  # the last entry of each cell
        final[:-1] = cell[1:] != cell[:-1]
        last = by_cell[final]
        last = last[v[last] != 0]
        a, r, c, v, line = a[last], r[last], c[last], v[last], line[last]
        bounds = np.searchsorted(a, np.arange(A + 1))
        matrices = []
        for act in range(A):
            lo, hi = bounds[act], bounds[act + 1]
            indptr = np.zeros(R + 1, dtype=np.int64)
            np.cumsum(np.bincount(r[lo:hi], minlength=R), out=indptr[1:])
            m = sp.csr_array((v[lo:hi], c[lo:hi], indptr), shape=(R, C))
            self._check_rows(m, act, head, row_kind, r[lo:hi], line[lo:hi])
            matrices.append(choose_storage(m, storage))
        return tuple(matrices)

    def _expand(self, sizes: tuple[int, int, int], a: np.ndarray, r: np.ndarray, c: np.ndarray,
                *rest: np.ndarray) -> tuple[np.ndarray, ...]:
        """Every entry with ``*`` becomes one entry per index it matches."""
        columns = (a, r, c, *rest)
        wild = (a == WILDCARD) | (r == WILDCARD) | (c == WILDCARD)
        counts = np.ones(int(wild.sum()), dtype=np.int64)
        for f, size in zip((a, r, c), sizes, strict=True):
            counts *= np.where(f[wild] == WILDCARD, size, 1)
        total = int(counts.sum()) + a.size - counts.size
        self.charge(total, pending=False)
        if not counts.size:
            return columns
        origin = np.repeat(np.flatnonzero(wild), counts)
        offset = np.arange(origin.size) - np.repeat(np.cumsum(counts) - counts, counts)
        expanded = []
        for f, size in reversed(list(zip((a, r, c), sizes, strict=True))):
            f = f[origin]
            radix = np.where(f == WILDCARD, size, 1)
            expanded.append(np.where(f == WILDCARD, offset % radix, f))
            offset //= radix
        expanded = [*reversed(expanded), *(x[origin] for x in rest)]
        return tuple(np.concatenate((x[~wild], y)) for x, y in zip(columns, expanded,
                                                                    strict=True))

    def _check_rows(self, m: sp.csr_array, act: int, head: _Preamble, row_kind: str,
                    rows: np.ndarray, lines: np.ndarray) -> None:
        sums = np.asarray(m.sum(axis=1)).ravel()
        off = np.abs(sums - 1.0)
        bad = np.flatnonzero(off > ROW_TOLERANCE)
        if bad.size:
            i = int(bad[0])
            set_at = lines[rows == i]
            where = f", last set at line {int(set_at.max())}" if set_at.size else ", never set"
            more = f" ({bad.size - 1} more rows too)" if bad.size > 1 else ""
            raise ModelError(
                f"{self.source}: {self.kind} of action {head.names['action'][act]!r}: the row "
                f"of {row_kind} {head.names['state'][i]!r} sums to {sums[i]:.9g}{where}; "
                f"expected 1 (within {ROW_TOLERANCE:g}){more}")
        fix = off > EXACT_TOLERANCE
        if fix.any():
            m.data /= np.repeat(np.where(fix, sums, 1.0), np.diff(m.indptr))


class _Rules:
    """Reward entries in file order, wildcards kept (they are the model's RewardRules)."""

    def __init__(self) -> None:
        self.chunks: list[tuple[np.ndarray, ...]] = []

    def block(self, a: int | np.ndarray, s: int | np.ndarray, s2: int | np.ndarray,
              z: int | np.ndarray, v: np.ndarray, line: int | np.ndarray,
              seq: int | np.ndarray) -> None:
        self.chunks.append(_columns((a, s, s2, z), v, line, seq))

    def build(self) -> RewardRules:
        if not self.chunks:
            return RewardRules.from_rows([])
        a, s, s2, z, v, line, seq = (np.concatenate(col) for col in zip(*self.chunks,
                                                                          strict=True))
        order = np.lexsort((seq, line))  # stable: a statement's entries keep their order
        return RewardRules(a[order], s[order], s2[order], z[order], v[order])


class _Body:
    """The T, O and R statements after the preamble."""

    def __init__(self, head: _Preamble, source: str, text: str, budget: Budget) -> None:
        self.head, self.source, self.text = head, source, text
        self.T = _Table("T", source, budget)
        self.O = _Table("O", source, budget)
        self.rules = _Rules()
        self.generic: list[tuple[int, str]] = []
        #: Lines of fast entries that follow a line of the token parser: a statement ends there.
        self.breaks: list[tuple[int, str]] = []

    def read(self, body: str, first_line: int) -> None:
        lookup = {kind: {**self.head.index[kind], **{str(i): i for i in
                                                     range(self.head.num(kind))}, "*": WILDCARD}
                  for kind in ("state", "action", "observation")}
        after_generic = False
        pos, line = 0, first_line
        while pos <= len(body):
            end = body.find("\n", pos + _CHUNK)
            end = len(body) if end < 0 else end
            chunk = body[pos:end]
            after_generic = self._chunk(chunk, line, lookup, after_generic)
            line += chunk.count("\n") + 1
            pos = end + 1
        self._parse_generic()

    def _chunk(self, chunk: str, first_line: int, lookup: dict[str, dict[str, int]],
               after_generic: bool) -> bool:
        """Take the fast entries of one chunk of lines; keep the others for the token parser.

        Returns whether the chunk ends with lines of the token parser (no fast entry after them).
        """
        rows = _FAST_LINE.findall(chunk)
        lines = chunk.split("\n")
        kinds = np.array([m[0] or ("R" if m[5] else "") for m in rows])
        fast = kinds != ""
        for kind, table, ids_at in (("T", self.T, _T_FIELDS), ("O", self.O, _O_FIELDS),
                                    ("R", self.rules, _R_FIELDS)):
            picked = np.flatnonzero(kinds == kind)
            sel = list(map(rows.__getitem__, picked.tolist()))
            ids = [_resolve(list(map(itemgetter(k), sel)), lookup[name]) for k, name in ids_at]
            value = np.fromiter(map(float, map(itemgetter(ids_at[-1][0] + 1), sel)),
                                dtype=np.float64, count=len(sel))
            # a name not declared, or a number too large: the token parser says where
            ok = np.logical_and.reduce([x != _MISSING for x in ids] + [np.abs(value) <= LARGEST])
            fast[picked[~ok]] = False
            table.block(*(x[ok] for x in ids), value[ok], picked[ok] + first_line, 0)
        generic = [i for i in np.flatnonzero(~fast).tolist() if lines[i].strip()]
        rows_taken = self._rows(lines, generic, first_line, lookup)
        if rows_taken:
            fast[rows_taken] = True
            generic = [i for i in generic if not fast[i]]
        fast_at = np.flatnonzero(fast)
        # A break: the first fast line after a generic one (or after the last chunk's end).
        starts = ([-1] if after_generic else []) + generic
        firsts = np.searchsorted(fast_at, starts, side="right")
        ends = [*starts[1:], len(lines)] if starts else []
        for j, end in zip(firsts.tolist(), ends, strict=True):
            if j < fast_at.size and fast_at[j] < end:
                i = int(fast_at[j])
                self.breaks.append((first_line + i, lines[i]))
        self.generic.extend((first_line + i, lines[i]) for i in generic)
        if generic:
            return not (fast_at.size and fast_at[-1] > generic[-1])
        return after_generic and not fast_at.size

    def _rows(self, lines: list[str], candidates: list[int], first_line: int,
              lookup: dict[str, dict[str, int]]) -> list[int]:
        """Take the lines among ``candidates`` that are one whole T or O row of plain numbers
        (``T: a : s p1 ... pS``, as the writer puts dense matrices); return their indices."""
        found: dict[str, list[tuple[int, int, int, list[str]]]] = {"T": [], "O": []}
        width = {"T": self.head.num("state"), "O": self.head.num("observation")}
        for i in candidates:
            m = _FAST_ROW.fullmatch(lines[i])
            if m is None:
                continue
            kind, action, state, numbers = m.groups()
            a = lookup["action"].get(action, _MISSING)
            r = lookup["state"].get(state, _MISSING)
            values = numbers.split()
            if _MISSING not in (a, r) and len(values) == width[kind]:
                found[kind].append((i, a, r, values))
        taken: list[int] = []
        for kind, table in (("T", self.T), ("O", self.O)):
            if not found[kind]:
                continue
            at, a, r, values = zip(*found[kind], strict=True)
            n = width[kind]
            numbers = np.array(list(map(float, chain.from_iterable(values)))).reshape(-1, n)
            good = np.flatnonzero((np.abs(numbers) <= LARGEST).all(axis=1))  # others: located
            at, a, r = (np.asarray(x)[good] for x in (at, a, r))
            table.block(np.repeat(a, n), np.repeat(r, n), np.tile(np.arange(n), len(at)),
                        numbers[good].ravel(), np.repeat(at + first_line, n), 0)
            taken.extend(at.tolist())
        return taken

    def _parse_generic(self) -> None:
        """Parse the lines the fast path left, a T/O/R token standing for each break."""
        tokens: list[Token] = []
        breaks: set[int] = set()
        pending = iter(self.breaks)
        nxt = next(pending, None)
        for lineno, text in self.generic:
            while nxt is not None and nxt[0] < lineno:
                breaks.add(len(tokens))
                tokens.append(next(tokenize_line(nxt[1], nxt[0])))
                nxt = next(pending, None)
            tokens.extend(tokenize_line(text, lineno))
        if nxt is not None:
            breaks.add(len(tokens))
            tokens.append(next(tokenize_line(nxt[1], nxt[0])))
        cur = Cursor(tokens, self.source, self.text)
        last_line, seq = -1, 0
        statements: dict[str, Callable[[Cursor, int, int], None]] = {
            "T": partial(self._distributions, self.T, "state"),
            "O": partial(self._distributions, self.O, "observation"), "R": self._reward}
        while not cur.at_end():
            if cur.i in breaks:
                cur.i += 1
                continue
            token = cur.next("T, O or R")
            seq = seq + 1 if token.line == last_line else 1
            last_line = token.line
            handler = statements.get(token.text)
            if handler is None:
                hint = ("the preamble comes before the first T, O or R"
                        if token.text in _PREAMBLE_WORDS else _keyword_hint(token.text))
                raise cur.error(token, "T:, O: or R:", hint)
            colon = cur.peek()
            if colon is None or colon.text != ":":
                raise cur.error(colon, f"':' after '{token.text}'", _reserved_hint(token))
            cur.i += 1
            handler(cur, token.line, seq)

    def _context(self, cur: Cursor, start: int) -> str:
        return "'" + " ".join(t.text for t in cur.tokens[start:cur.i]) + "'"

    def _distributions(self, table: _Table, cols: str, cur: Cursor, line: int,
                       seq: int) -> None:
        """``T: a [: s [: s' p | row] | matrix]``, or the same for O (columns: observations)."""
        start = cur.i - 2
        head, S, C = self.head, self.head.num("state"), self.head.num(cols)
        a = head.id(cur, "action")
        if not cur.accept(":"):
            self._matrix(table, cur, a, S, C, line, seq, self._context(cur, start))
            return
        r = head.id(cur, "state")
        if cur.accept(":"):
            c = head.id(cur, cols)
            table.entry(a, r, c, float(_probabilities(cur, 1, self._context(cur, start))[0]),
                        line, seq)
            return
        table.block(a, r, np.arange(C), self._row(table, cur, C, self._context(cur, start)),
                    line, seq)

    def _reward(self, cur: Cursor, line: int, seq: int) -> None:
        start = cur.i - 2
        head, S, Z = self.head, self.head.num("state"), self.head.num("observation")
        a = head.id(cur, "action")
        cur.expect(":")
        s = head.id(cur, "state")
        if not cur.accept(":"):
            values = _numbers(cur, S * Z, self._context(cur, start))
            self.rules.block(a, s, np.repeat(np.arange(S), Z), np.tile(np.arange(Z), S),
                             values, line, seq)
            return
        s2 = head.id(cur, "state")
        if not cur.accept(":"):
            values = _numbers(cur, Z, self._context(cur, start))
            self.rules.block(a, s, s2, np.arange(Z), values, line, seq)
            return
        z = head.id(cur, "observation")
        self.rules.block(a, s, s2, z, _numbers(cur, 1, self._context(cur, start)), line, seq)

    def _row(self, table: _Table, cur: Cursor, n: int, what: str) -> np.ndarray:
        token = cur.peek()
        if token is not None and token.text == "uniform":
            cur.i += 1
            return np.full(n, 1.0 / n)
        if token is not None and token.text == "reset" and table is self.T:
            cur.i += 1
            return self.head.start
        if token is not None and token.text in ("identity", "reset"):
            raise cur.error(token, f"'uniform' or {n} probabilities for {what}",
                            f"'{token.text}' is for whole T matrices" if token.text == "identity"
                            else "'reset' is for rows of T")
        return _probabilities(cur, n, what)

    def _matrix(self, table: _Table, cur: Cursor, a: int, rows: int, cols: int, line: int,
                seq: int, what: str) -> None:
        token = cur.peek()
        table.clear(a, line, seq)
        if token is not None and token.text == "uniform":
            cur.i += 1
            table.charge(rows * cols * (self.head.num("action") if a == WILDCARD else 1))
            table.block(a, np.repeat(np.arange(rows), cols), np.tile(np.arange(cols), rows),
                        np.full(rows * cols, 1.0 / cols), line, seq)
        elif token is not None and token.text == "identity" and table is self.T:
            cur.i += 1
            table.block(a, np.arange(rows), np.arange(rows), np.ones(rows), line, seq)
        elif token is not None and token.text in ("identity", "reset"):
            raise cur.error(token, f"'uniform' or {rows * cols} probabilities for {what}",
                            f"'{token.text}' is for " + ("T matrices" if token.text == "identity"
                                                         else "rows of T"))
        else:
            values = _probabilities(cur, rows * cols, what).reshape(rows, cols)
            r, c = np.nonzero(values)
            table.block(a, r, c, values[r, c], line, seq)


def _resolve(texts: list[str], table: dict[str, int]) -> np.ndarray:
    return np.fromiter(map(table.get, texts, repeat(_MISSING, len(texts))), dtype=np.int64,
                       count=len(texts))


# ----------------------------------------------------------------------------- writing


def dump_pomdp(model: POMDP) -> str:
    """``model`` as a normalized .POMDP text: names kept, ``values: reward``, a start vector,
    T and O per action as rows or (when mostly 0) nonzero entries, reward entries in order with
    ``*`` for wildcards, every number in full precision (``repr``)."""
    check_consistency(model)
    kinds = (("states", "state", model.states), ("actions", "action", model.actions),
             ("observations", "observation", model.observations))
    out = [f"# {' '.join(model.source.split())}, written by vigia\n",
           f"discount: {float(model.discount)!r}\n",
           "values: reward\n"]
    for word, kind, names in kinds:
        out.append(f"{word}: {_declaration(names, kind, model.source)}\n")
    out.append(f"start: {_numbers_text(model.start)}\n")
    for letter, matrices, cols in (("T", model.T, model.states),
                                   ("O", model.O, model.observations)):
        for name, m in zip(model.actions, matrices, strict=True):
            out.append(_matrix_text(letter, name, m, model.states, cols))
    rules = model.rewards
    wild = [(names, np.array((*names, "*"), dtype=object)) for names in
            (model.actions, model.states, model.states, model.observations)]
    columns = [table[idx] for (_, table), idx in
               zip(wild, (rules.action, rules.state, rules.next_state, rules.observation),
                   strict=True)]
    if len(rules):
        out.extend(f"R: {a} : {s} : {s2} : {z} {v!r}\n" for a, s, s2, z, v in
                   zip(*columns, rules.value.tolist(), strict=True))
    return "".join(out)


def write_pomdp(model: POMDP, path: str | Path) -> None:
    """Write ``model`` to ``path`` as :func:`dump_pomdp` does."""
    write_text(path, dump_pomdp(model))


def _declaration(names: tuple[str, ...], kind: str, source: str) -> str:
    if names == tuple(str(i) for i in range(len(names))):
        return str(len(names))
    for name in names:
        if not NAME.fullmatch(name) or name in RESERVED:
            raise ModelError(f"{source}: the {kind} name {name!r} cannot be written in "
                             "Cassandra's format (a letter, then letters, digits, '_' or '-'; "
                             "not a reserved word)")
    return " ".join(names)


def _numbers_text(values: np.ndarray) -> str:
    return " ".join(map(repr, (values + 0.0).tolist()))  # + 0.0 turns -0.0 into 0.0


def _matrix_text(letter: str, action: str, m: Matrix, rows: tuple[str, ...],
                 cols: tuple[str, ...]) -> str:
    """One row per line when at least a third of the matrix is nonzero, else its nonzero
    entries, one per line."""
    coo = sp.coo_array(m)
    keep = coo.data != 0
    if 3 * np.count_nonzero(keep) > m.shape[0] * m.shape[1]:
        return "".join(f"{letter}: {action} : {name} {_numbers_text(row)}\n"
                       for name, row in zip(rows, _dense_rows(m), strict=True))
    return "".join(f"{letter}: {action} : {rows[r]} : {cols[c]} {v!r}\n" for r, c, v in
                   zip(coo.row[keep].tolist(), coo.col[keep].tolist(),
                       coo.data[keep].tolist(), strict=True))


def _dense_rows(m: Matrix) -> Iterator[np.ndarray]:
    """The rows of ``m`` as dense vectors, one at a time (a sparse ``m`` is never made dense)."""
    if not sp.issparse(m):
        yield from m
        return
    for lo, hi in pairwise(m.indptr.tolist()):
        row = np.zeros(m.shape[1])
        row[m.indices[lo:hi]] = m.data[lo:hi]
        yield row
