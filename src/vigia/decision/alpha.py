"""The policy a set of alpha vectors defines (:class:`~vigia.core.alpha.AlphaVectors`, re-exported
here from the bottom layer)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from vigia.belief import as_beliefs
from vigia.core.alpha import AlphaVectors
from vigia.decision.base import Decision, Decisor

if TYPE_CHECKING:
    from vigia.model.pomdp import POMDP


class AlphaVectorPolicy(Decisor):
    """Acts by the alpha vector that wins at the belief: a solved (near-optimal) policy."""

    name = "POLICY"

    def __init__(self, model: POMDP, alpha: AlphaVectors) -> None:
        alpha.check_for(model)
        self.model = model
        self.alpha = alpha

    def decide(self, belief: np.ndarray) -> Decision:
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

    def decide_batch(self, beliefs: np.ndarray) -> np.ndarray:
        beliefs = as_beliefs(beliefs, self.model.num_states, 2)
        return self.alpha.actions[np.argmax(beliefs @ self.alpha.vectors.T, axis=1)]
