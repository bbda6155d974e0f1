"""Tokens of Cassandra's .POMDP format and of vigia's factored superset of it.

A token is a run of characters other than whitespace, ``:`` and ``#``, or a ``:`` alone; ``#``
starts a comment that runs to the end of the line; CRLF and CR line ends are accepted. Every token
keeps its line and column (both from 1) so that errors can say ``FILE:LINE:COL``.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Iterator
from typing import NamedTuple

from vigia.errors import ParseError

#: The largest magnitude a number in a model file may have: beyond it an expected reward (a sum
#: of products with row sums up to 1 + ROW_TOLERANCE) could overflow to inf (1.797e308 does).
LARGEST = 1e306
#: What an error about a larger number suggests.
LARGEST_HINT = ("larger numbers (or inf) would make expected rewards or values overflow; "
                "scale the rewards down")
_TOKEN = re.compile(r"[^\s:#]+|:")
_NUMBER = re.compile(r"[+-]?\d+\.?\d*(?:[eE][+-]?\d+)?")
_LEADING_DOT = re.compile(r"[+-]?\.\d")


class Token(NamedTuple):
    """One token and where it starts (a named tuple: files make millions of them)."""

    text: str
    line: int
    col: int

    @property
    def is_number(self) -> bool:
        return _NUMBER.fullmatch(self.text) is not None

    def describe(self) -> str:
        return f"{self.text!r}"


def normalize_newlines(text: str) -> str:
    """``text`` with CRLF and CR line ends made LF; columns stay where they were."""
    return text.replace("\r\n", "\n").replace("\r", "\n") if "\r" in text else text


def tokenize_line(line: str, lineno: int) -> Iterator[Token]:
    """Yield the tokens of one line (without its line end), a comment dropped."""
    code = line.split("#", 1)[0]
    for m in _TOKEN.finditer(code):
        yield Token(m.group(), lineno, m.start() + 1)


def tokenize(text: str) -> Iterator[Token]:
    """Yield the tokens of ``text`` in order, comments dropped; only line ends start lines."""
    for lineno, line in enumerate(normalize_newlines(text).split("\n"), start=1):
        yield from tokenize_line(line, lineno)


class Cursor:
    """A read position over a token sequence, with ``FILE:LINE:COL`` errors for what it expects."""

    def __init__(self, tokens: Iterable[Token], source: str, text: str = "") -> None:
        self.tokens = list(tokens)
        self.i = 0
        self.source = source
        text = normalize_newlines(text)
        self._end_line = max(1, text.count("\n") + 1) if text else (
            self.tokens[-1].line if self.tokens else 1)

    def at_end(self) -> bool:
        return self.i >= len(self.tokens)

    def peek(self, ahead: int = 0) -> Token | None:
        j = self.i + ahead
        return self.tokens[j] if j < len(self.tokens) else None

    def next(self, expected: str) -> Token:
        token = self.peek()
        if token is None:
            raise self.error(None, expected)
        self.i += 1
        return token

    def expect(self, text: str) -> Token:
        token = self.next(repr(text))
        if token.text != text:
            raise self.error(token, repr(text))
        return token

    def accept(self, text: str) -> bool:
        token = self.peek()
        if token is not None and token.text == text:
            self.i += 1
            return True
        return False

    def number(self, expected: str = "a number") -> float:
        """The next token as a number of magnitude at most :data:`LARGEST`."""
        token = self.next(expected)
        if not token.is_number:
            raise self.error(token, expected)
        if not abs(float(token.text)) <= LARGEST:
            raise self.error(token, f"{expected} of magnitude at most {LARGEST:g}", LARGEST_HINT)
        return float(token.text)

    def error(self, token: Token | None, expected: str, hint: str | None = None) -> ParseError:
        if token is None:
            return ParseError(self.source, self._end_line, 1, "the end of the file", expected, hint)
        if hint is None and _LEADING_DOT.match(token.text) and not token.is_number:
            hint = "write a leading zero: 0.5, not .5"
        return ParseError(self.source, token.line, token.col, token.describe(), expected, hint)
