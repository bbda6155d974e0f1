"""The numbers of a model file, each by a name a person can write, and the file with new ones.

A sweep, a sensitivity study or a fit changes a model's numbers without touching its structure.
Every number of a factored (or Cassandra) file gets a name from the statement it sits in: the
words of the statement's head (``transition RT FP given PP``) and the word just before the number
(``arise``, ``leak``, a noisy-OR parent ``NNP``); a row of numbers is numbered (``to 1``,
``to 2``); a name that recurs gets ``#2``, ``#3``. So ``transition: NNP : FP : arise 0.015`` is
``transition NNP FP arise`` and the ``RT 0.7`` under ``observation: EPM : FP : noisy-or`` is
``observation EPM FP RT``. :func:`with_numbers` writes new values in place, comments kept.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from vigia.errors import ConfigError, UnknownNameError
from vigia.formats.lexer import Token, normalize_newlines, tokenize_line


@dataclass(frozen=True)
class ModelNumber:
    """One number of a model file: its name, value and where its text is."""

    name: str
    value: float
    line: int
    col: int
    text: str

    @property
    def is_probability(self) -> bool:
        """Whether the statement reads it as a probability (every number but rewards, values
        and the discount)."""
        head = self.name.split(" ", 1)[0]
        return head in ("transition", "observation", "T", "O", "start")


def model_numbers(text: str) -> list[ModelNumber]:
    """Every number of a model ``text`` in file order, named as the module says."""
    found: list[ModelNumber] = []
    seen: dict[str, int] = {}
    head: list[str] = []
    for lineno, line in enumerate(normalize_newlines(text).split("\n"), start=1):
        tokens = list(tokenize_line(line, lineno))
        colons = [i for i, t in enumerate(tokens) if t.text == ":"]
        if colons and colons[0] == 1:  # a new statement: ``word : ...``
            head = [t.text for t in tokens[:colons[-1]] if t.text != ":"]
            tokens = tokens[colons[-1] + 1:]
        # else a continuation line (a noisy-OR parent, a matrix row) under the last head
        for word, group in _groups(tokens):
            base = " ".join([*head, *word])
            for k, token in enumerate(group, start=1):
                name = f"{base} {k}" if len(group) > 1 else base
                seen[name] = seen.get(name, 0) + 1
                if seen[name] > 1:
                    name = f"{name} #{seen[name]}"
                found.append(ModelNumber(name, float(token.text), lineno, token.col, token.text))
    return found


def _groups(tokens: list[Token]) -> list[tuple[list[str], list[Token]]]:
    """The runs of numbers in ``tokens``, each with the word before it (none at the start)."""
    groups: list[tuple[list[str], list[Token]]] = []
    word: list[str] = []
    follows = False  # the last token was a number
    for token in tokens:
        if not token.is_number:
            word, follows = [token.text], False
        elif follows:
            groups[-1][1].append(token)
        else:
            groups.append((word, [token]))
            follows = True
    return groups


def with_numbers(text: str, values: Mapping[str, float], source: str = "<model>") -> str:
    """``text`` with the named numbers replaced by ``values`` (comments and layout kept).

    An unknown name is an :class:`UnknownNameError` with the closest names; a value that is not
    finite a :class:`ConfigError`. Whether the new numbers still make a model is for its reader
    to say.
    """
    numbers = {n.name: n for n in model_numbers(text)}
    for name, value in values.items():
        if name not in numbers:
            raise UnknownNameError(f"number of {source}", name, numbers)
        if not math.isfinite(value):
            raise ConfigError(f"{source}: {name} = {value!r} is not a finite number")
    lines = normalize_newlines(text).split("\n")
    by_line: dict[int, list[tuple[ModelNumber, float]]] = {}
    for name, value in values.items():
        n = numbers[name]
        by_line.setdefault(n.line, []).append((n, float(value)))
    for lineno, changes in by_line.items():
        line = lines[lineno - 1]
        for n, value in sorted(changes, key=lambda c: -c[0].col):  # right to left
            line = line[:n.col - 1] + f"{value:.10g}" + line[n.col - 1 + len(n.text):]
        lines[lineno - 1] = line
    return "\n".join(lines)
