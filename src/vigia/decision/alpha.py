"""Alpha-vector value functions and the policy they define.

A set of alpha vectors is how point-based solvers (vigia's own, pomdp-solve, SARSOP) hand over a
policy: ``V(b) = max_i vectors[i] . b``, and the action of the winning vector is the one to take.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from vigia.belief import as_beliefs
from vigia.decision.base import Decision, Decisor
from vigia.errors import ModelError

if TYPE_CHECKING:
    from vigia.model.pomdp import POMDP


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

    def check_for(self, model: POMDP) -> None:
        """Raise :class:`ModelError` unless these vectors can act in ``model``."""
        if self.num_states != model.num_states:
            raise ModelError(f"the alpha vectors have {self.num_states} entries but "
                             f"{model.source} has {model.num_states} states")
        if self.actions.max() >= model.num_actions:
            raise ModelError(f"an alpha vector names action {int(self.actions.max())} but "
                             f"{model.source} has only {model.num_actions} actions")


class AlphaVectorPolicy(Decisor):
    """Acts by the alpha vector that wins at the belief: a solved (near-optimal) policy."""

    name = "POLICY"

    def __init__(self, model: POMDP, alpha: AlphaVectors) -> None:
        alpha.check_for(model)
        self.model = model
        self.alpha = alpha

    def decide(self, belief: np.ndarray, true_state: int | None = None) -> Decision:
        values = self.alpha.vectors @ as_beliefs(belief, self.model.num_states, 1)
        best = int(np.argmax(values))
        action = int(self.alpha.actions[best])
        names = self.model.actions
        numbers: dict[str, object] = {"vector": best, "value": float(values[best])}
        reason = f"vector {best} ({names[action]}) is worth {values[best]:.6g}"
        others = self.alpha.actions != action
        if others.any():
            rival = int(np.flatnonzero(others)[np.argmax(values[others])])
            rival_action = names[int(self.alpha.actions[rival])]
            numbers["runner_up"] = {"vector": rival, "action": rival_action,
                                    "value": float(values[rival])}
            reason += f"; the best other action, {rival_action}, {values[rival]:.6g}"
        return Decision(action, self.name, reason, numbers)

    def decide_batch(
        self, beliefs: np.ndarray, true_states: np.ndarray | None = None
    ) -> np.ndarray:
        beliefs = as_beliefs(beliefs, self.model.num_states, 2)
        return self.alpha.actions[np.argmax(beliefs @ self.alpha.vectors.T, axis=1)]
