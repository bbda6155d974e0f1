"""The typed errors of vigia.

Every error that bad input can cause is a :class:`VigiaError`. Its message names the input (a file
with ``FILE:LINE:COL``, or the offending value), says what was found and what was expected, and
where it helps, what to do. The command line prints the message and exits with status 2; it never
shows a traceback for bad input.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class VigiaError(Exception):
    """Base class of every error vigia raises for bad input or an impossible request."""


def did_you_mean(name: str, choices: Iterable[str]) -> str:
    """A ``" (did you mean 'x'?)"`` suffix for a misspelt name, or ``""`` when nothing is close."""
    close = difflib.get_close_matches(name, list(choices), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


class ParseError(VigiaError):
    """A model or policy file that does not follow its grammar.

    Reads ``FILE:LINE:COL: found ..., expected ...`` with an optional hint on a second line.
    """

    def __init__(
        self,
        file: str,
        line: int,
        col: int,
        found: str,
        expected: str,
        hint: str | None = None,
    ) -> None:
        self.file, self.line, self.col = file, line, col
        self.found, self.expected, self.hint = found, expected, hint
        message = f"{file}:{line}:{col}: found {found}, expected {expected}"
        if hint:
            message += f"\n  hint: {hint}"
        super().__init__(message)


class ModelError(VigiaError):
    """A model whose numbers are inconsistent: a row that is no distribution, sizes that differ."""


class MemoryBudgetError(VigiaError):
    """A model whose declared sizes would not fit the memory budget; raised before allocating."""


class UnknownNameError(VigiaError, KeyError):
    """A state, action, observation, strategy, scenario ... name that does not exist."""

    def __init__(self, kind: str, name: str, choices: Iterable[str]) -> None:
        choices = list(choices)
        shown = ", ".join(choices[:12]) + (", ..." if len(choices) > 12 else "")
        self.kind, self.name = kind, name
        super().__init__(f"unknown {kind} {name!r}{did_you_mean(name, choices)}; known: {shown}")

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


class ImpossibleObservationError(VigiaError):
    """An observation that has probability zero under the belief and the action taken."""


class ConfigError(VigiaError):
    """A configuration file or value that is malformed or out of range."""


class ReadError(VigiaError):
    """A file that cannot be read at all: missing, unreadable, too large, nested too deeply, or
    one on which a third-party parser failed. The message names the file."""
