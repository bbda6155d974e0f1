"""Alpha-vector value functions: how point-based solvers hand over a policy.

``V(b) = max_i vectors[i] . b``, and the action of the winning vector is the one to take
(vigia's own solvers, pomdp-solve and SARSOP all write them).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from vigia.errors import ModelError


class _Sized(Protocol):
    """What :meth:`AlphaVectors.check_for` reads of a model (a :class:`vigia.model.POMDP`)."""

    source: str
    num_states: int
    num_actions: int


class AlphaVectors:
    """Vectors ``(N, S)`` with an action index each ``(N,)``: a convex, piecewise-linear value."""

    def __init__(self, actions: np.ndarray, vectors: np.ndarray) -> None:
        actions = np.asarray(actions)
        vectors = np.asarray(vectors, dtype=np.float64)
        if vectors.ndim != 2 or vectors.shape[0] == 0:
            raise ModelError(f"alpha vectors must form a non-empty (N, S) array, "
                             f"got shape {vectors.shape}")
        if actions.shape != (vectors.shape[0],):
            raise ModelError(f"{vectors.shape[0]} alpha vectors but {actions.size} actions")
        if not np.issubdtype(actions.dtype, np.integer) or actions.min() < 0:
            raise ModelError("alpha-vector actions must be non-negative integer indices")
        if not np.all(np.isfinite(vectors)):
            raise ModelError("alpha vectors have non-finite entries")
        self.actions = actions.astype(np.int64)
        self.vectors = vectors

    def __len__(self) -> int:
        return int(self.vectors.shape[0])

    @property
    def num_states(self) -> int:
        return int(self.vectors.shape[1])

    def value(self, belief: np.ndarray) -> float:
        """``max_i vectors[i] . belief``: the value the vectors promise at ``belief``."""
        return float(np.max(self.vectors @ belief))

    def best(self, belief: np.ndarray) -> int:
        """Index of the vector that wins at ``belief`` (the first one on ties)."""
        return int(np.argmax(self.vectors @ belief))

    def check_for(self, model: _Sized) -> None:
        """Raise :class:`ModelError` unless these vectors can act in ``model``."""
        if self.num_states != model.num_states:
            raise ModelError(f"the alpha vectors have {self.num_states} entries but "
                             f"{model.source} has {model.num_states} states")
        if self.actions.max() >= model.num_actions:
            raise ModelError(f"an alpha vector names action {int(self.actions.max())} but "
                             f"{model.source} has only {model.num_actions} actions")


__all__ = ["AlphaVectors"]
