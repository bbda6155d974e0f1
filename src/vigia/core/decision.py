"""What a decisor returns, and the one way every decisor breaks ties."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: Scores within ``TIE_TOLERANCE * (1 + |best|)`` of the best count as tied (rounding noise
#: of a batch matrix product against a single one must not change a choice).
TIE_TOLERANCE = 1e-9


def first_best(scores: np.ndarray, axis: int = -1) -> np.ndarray:
    """Index of the highest score along ``axis``; ties (see :data:`TIE_TOLERANCE`) go to the
    lowest index, so every decisor breaks ties the same, deterministic way."""
    best = scores.max(axis=axis, keepdims=True)
    return np.argmax(scores >= best - TIE_TOLERANCE * (1.0 + np.abs(best)), axis=axis)


@dataclass(frozen=True)
class Decision:
    """An action index, the decisor's name, and the numbers that made it choose so."""

    action: int
    decisor: str
    reason: str
    #: The numbers used, e.g. ``{"votes": {...}}`` or ``{"q": {...}, "entropy": 0.4}``.
    numbers: dict[str, object] = field(default_factory=dict)
    #: A behavior of the navigation stack to run in place of ``action`` (a baseline running
    #: Nav2's ``spin``, ``wait``, ...; see docs/bench.md); the belief is updated as for
    #: ``action``, the model's action it counts as. ``None``: run ``action`` itself.
    command: str | None = None


__all__ = ["TIE_TOLERANCE", "Decision", "first_best"]
