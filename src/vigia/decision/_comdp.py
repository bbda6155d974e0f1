"""Decisors over the COMDP policy (paper section 5.2, after Cassandra 1998): MLS, AV, QMDP.

Each reads a :class:`~vigia.solvers.mdp.MDPSolution` of the model: MLS acts by the COMDP policy
in the most likely state (eq. 7); AV and QMDP both score each action by a belief-weighted sum
``P_a(b) = sum_s b(s) W[s, a]`` and take the best, with ``W`` the policy's votes ``d(pi(s), a)``
for AV (eq. 8-10) and the action values ``Q(a, s)`` for QMDP (eq. 11). Ties go to the lowest
index. (OMNI, the policy in the true state, is the simulator's oracle: :mod:`vigia.sim.oracle`.)
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from vigia.belief import as_beliefs
from vigia.decision.base import Decision, Decisor, first_best
from vigia.model import POMDP

if TYPE_CHECKING:
    from vigia.solvers.mdp import MDPSolution


def policy_votes(policy: np.ndarray, num_actions: int) -> np.ndarray:
    """The ``(S, A)`` matrix ``d(pi(s), a)`` of eq. 9: 1 where the policy picks ``a`` in ``s``."""
    votes = np.zeros((policy.shape[0], num_actions))
    votes[np.arange(policy.shape[0]), policy] = 1.0
    return votes


class MostLikelyState(Decisor):
    """MLS (eq. 7): the COMDP action of the most likely state (ties: the lowest state index)."""

    name = "MLS"

    def __init__(self, model: POMDP, mdp: MDPSolution) -> None:
        self.model, self.policy = model, mdp.policy

    def decide(self, belief: np.ndarray) -> Decision:
        belief = as_beliefs(belief, self.model.num_states, 1)
        s = int(first_best(belief))
        a = int(self.policy[s])
        state = self.model.states[s]
        return Decision(a, self.name,
                        f"most likely state {state} (p={belief[s]:.3g}): COMDP policy "
                        f"{self.model.actions[a]}",
                        {"state": state, "probability": float(belief[s])})

    def decide_batch(self, beliefs: np.ndarray) -> np.ndarray:
        return self.policy[first_best(as_beliefs(beliefs, self.model.num_states, 2), axis=1)]


class BeliefWeightedScore(Decisor):
    """The best action by ``P_a(b) = sum_s b(s) W[s, a]``: AV with ``W`` the policy's votes,
    QMDP with ``W`` the COMDP action values. ``label`` names the scores in the reason."""

    def __init__(self, name: str, model: POMDP, weights: np.ndarray, label: str) -> None:
        self.name, self.model, self.label = name, model, label
        self.weights = np.ascontiguousarray(weights, dtype=np.float64)

    def decide(self, belief: np.ndarray) -> Decision:
        scores = as_beliefs(belief, self.model.num_states, 1) @ self.weights
        a = int(first_best(scores))
        return Decision(a, self.name,
                        f"highest {self.label} {scores[a]:.4g} for {self.model.actions[a]}",
                        {self.label: dict(zip(self.model.actions, scores.tolist(),
                                              strict=True))})

    def decide_batch(self, beliefs: np.ndarray) -> np.ndarray:
        return first_best(as_beliefs(beliefs, self.model.num_states, 2) @ self.weights, axis=1)


def action_voting(model: POMDP, mdp: MDPSolution) -> BeliefWeightedScore:
    """AV (eq. 8-10): each state votes, with its probability, for its COMDP action."""
    return BeliefWeightedScore("AV", model, policy_votes(mdp.policy, model.num_actions),
                               "votes")


def qmdp(model: POMDP, mdp: MDPSolution) -> BeliefWeightedScore:
    """QMDP (eq. 11): the action of highest expected COMDP action value."""
    return BeliefWeightedScore("QMDP", model, mdp.Q.T, "q")
