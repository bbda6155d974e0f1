"""The dual-mode strategies D-X and A-X (Cassandra 1998, dual-mode control; paper section 5.2).

While the belief is certain enough, act by the strategy X (MLS, AV or QMDP); when it is not,
act to gain information: take the action whose expected posterior entropy
``sum_z Pr(z|b,a) H(b_z^a)`` is lowest. D-X measures the entropy of the state distribution
``b``; A-X measures the entropy of the action distribution ``P_a(b) = sum_s b(s) d(pi(s), a)``
(the COMDP policy's votes, eq. 8), which ignores uncertainty that does not change the action.

Entropies are normalized, ``H(p) / log n`` with ``n`` the number of states (D-X) or actions
(A-X), so the threshold ``K`` lies in ``[0, 1]``: entropy at or below ``K`` acts by X, above it
reduces entropy. Ties go to the lowest action index.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from vigia.belief import BeliefUpdater, as_beliefs
from vigia.decision._comdp import policy_votes
from vigia.decision.base import Decision, Decisor, first_best
from vigia.errors import ConfigError
from vigia.model import POMDP

EntropyOf = Literal["state", "action"]


def _plogp(p: np.ndarray) -> np.ndarray:
    """``p log p`` entrywise, 0 where ``p`` is 0."""
    return p * np.log(p, out=np.zeros_like(p), where=p > 0.0)


def _negative_plogp(p: np.ndarray) -> np.ndarray:
    """``-sum p log p`` over the last axis, for unnormalized rows too."""
    return 0.0 - _plogp(p).sum(axis=-1)  # 0.0 - x: no -0.0 in the reasons


def _grouped_negative_plogp(p: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """``-sum p log p`` over each group of columns of ``p`` (B, C); groups begin at ``starts``."""
    return -np.add.reduceat(_plogp(p), starts, axis=1)


def _side_by_side(blocks: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The blocks as one matrix, and the column where each begins."""
    starts = np.cumsum([0] + [b.shape[1] for b in blocks[:-1]])
    return np.ascontiguousarray(np.hstack(blocks)), starts


class DualMode(Decisor):
    """D-X (``entropy_of="state"``) or A-X (``entropy_of="action"``) around the decisor X.

    The expected entropies of all actions come from products of the beliefs with matrices
    made once, side by side for all actions: ``T[a] O[a]`` (the observation's distribution),
    for A-X ``T[a]`` times the joint ``Pr(pi(s') = a', z | s')``, for D-X ``T[a] H(z | s')``
    and, per action, the predicted belief ``b T[a]`` itself.
    """

    def __init__(self, model: POMDP, base: Decisor, policy: np.ndarray, threshold: float,
                 entropy_of: EntropyOf) -> None:
        if not 0.0 <= threshold <= 1.0:
            raise ConfigError(f"the entropy threshold K of {entropy_of[0].upper()}-{base.name} "
                              f"must lie in [0, 1] (entropy normalized by log n), not "
                              f"{threshold!r}")
        self.name = f"{'D' if entropy_of == 'state' else 'A'}-{base.name}"
        self.model, self.base, self.threshold = model, base, float(threshold)
        self.entropy_of: EntropyOf = entropy_of
        size = model.num_states if entropy_of == "state" else model.num_actions
        self._scale = float(np.log(size)) if size > 1 else 1.0
        self._votes = policy_votes(policy, model.num_actions)
        observed, joint = [], []
        for a in range(model.num_actions):
            O = model.dense_O(a)
            O = O[:, O.any(axis=0)]  # the observations a can produce
            T = model.T[a]
            observed.append(np.asarray(T @ O))
            if entropy_of == "state":
                joint.append(np.asarray(T @ _negative_plogp(O))[:, None])
            else:
                both = (self._votes[:, :, None] * O[:, None, :]).reshape(O.shape[0], -1)
                joint.append(np.asarray(T @ both[:, both.any(axis=0)]))
        self._observed, self._observed_starts = _side_by_side(observed)
        self._joint, self._joint_starts = _side_by_side(joint)
        self._updater = BeliefUpdater(model)  # D-X needs the predicted beliefs themselves

    def entropy(self, beliefs: np.ndarray) -> np.ndarray:
        """The normalized entropy of each belief's state (D-X) or action (A-X) distribution."""
        dist = beliefs if self.entropy_of == "state" else beliefs @ self._votes
        return _negative_plogp(dist) / self._scale

    def expected_entropy(self, beliefs: np.ndarray) -> np.ndarray:
        """``(B, A)``: ``sum_z Pr(z|b,a) H(b_z^a)`` normalized, for beliefs ``(B, S)``.

        It is the conditional entropy ``H(X | z) = H(X, z) - H(z)`` of the next state
        (``X = s'``, where ``H(s', z) = H(s') + E H(z | s')``) or of its COMDP action
        (``X = pi(s')``), under ``Pr(s', z) = (b T[a])(s') O[a](s', z)``; observations an
        action cannot produce drop out.
        """
        beliefs = np.atleast_2d(beliefs)
        if self.entropy_of == "action":
            joint = _grouped_negative_plogp(beliefs @ self._joint, self._joint_starts)
        else:
            predicted = np.empty(beliefs.shape)
            joint = np.stack([_negative_plogp(self._updater.predict_batch(beliefs, a, predicted))
                              for a in range(self.model.num_actions)], axis=1)
            joint += beliefs @ self._joint
        found = joint - _grouped_negative_plogp(beliefs @ self._observed,
                                                self._observed_starts)
        # H(X | z) >= 0; rounding can leave -1e-16 where it is 0.
        return np.maximum(found / self._scale, 0.0)

    def decide(self, belief: np.ndarray) -> Decision:
        belief = as_beliefs(belief, self.model.num_states, 1)
        h = float(self.entropy(belief))
        if h <= self.threshold:
            inner = self.base.decide(belief)
            return Decision(inner.action, self.name,
                            f"{self.entropy_of} entropy {h:.3f} <= K={self.threshold:g}: "
                            f"{inner.reason}",
                            {"entropy": h, "threshold": self.threshold, **inner.numbers})
        expected = self.expected_entropy(belief)[0]
        a = int(first_best(-expected))
        return Decision(a, self.name,
                        f"{self.entropy_of} entropy {h:.3f} > K={self.threshold:g}: "
                        f"{self.model.actions[a]} leaves the least expected entropy "
                        f"({expected[a]:.3f})",
                        {"entropy": h, "threshold": self.threshold,
                         "expected_entropy": dict(zip(self.model.actions, expected.tolist(),
                                                      strict=True))})

    def decide_batch(self, beliefs: np.ndarray) -> np.ndarray:
        beliefs = as_beliefs(beliefs, self.model.num_states, 2)
        certain = self.entropy(beliefs) <= self.threshold
        actions = np.empty(beliefs.shape[0], dtype=np.int64)
        if certain.any():
            actions[certain] = self.base.decide_batch(beliefs[certain])
        if not certain.all():
            actions[~certain] = first_best(-self.expected_entropy(beliefs[~certain]), axis=1)
        return actions
