"""The one interface every decisor follows: a belief in, an action and its reasons out.

A decisor is made from a model (and whatever it was solved into: a COMDP policy, Q values, alpha
vectors). :meth:`Decisor.decide` serves the supervisor, one belief at a time, and explains itself;
:meth:`Decisor.decide_batch` serves the simulator, many beliefs at once, without explanations.
``true_states`` is given only by evaluation code; only the omniscient bound reads it.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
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


class Decisor(ABC):
    """Maps a belief over states to an action."""

    #: The strategy's name as tables and the command line show it (``MLS``, ``D-QMDP``, ...).
    name: str

    @abstractmethod
    def decide(self, belief: np.ndarray, true_state: int | None = None) -> Decision:
        """The action for one belief ``(S,)``, with the reason; called once per supervision step."""

    def decide_batch(
        self, beliefs: np.ndarray, true_states: np.ndarray | None = None
    ) -> np.ndarray:
        """Actions ``(B,)`` for beliefs ``(B, S)``; override with a vectorized version."""
        states = [None] * len(beliefs) if true_states is None else list(true_states)
        return np.array([self.decide(b, s).action for b, s in zip(beliefs, states, strict=True)],
                        dtype=np.int64)

    def reset(self) -> None:  # noqa: B027 - most decisors are stateless
        """Forget any memory at the start of an episode or task (round-robin baselines use it)."""
