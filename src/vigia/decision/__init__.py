"""Decisors: from a belief to an action, with the reason (paper section 5.2).

:func:`make_decisor` builds any strategy of :data:`STRATEGIES` by name; the COMDP strategies
solve the model's MDP once unless given its solution.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from vigia.decision.base import TIE_TOLERANCE, Decision, Decisor, first_best
from vigia.decision.comdp import (
    BeliefWeightedScore,
    MostLikelyState,
    Omniscient,
    action_voting,
    policy_votes,
    qmdp,
)
from vigia.decision.dual import DualMode
from vigia.errors import ConfigError, UnknownNameError
from vigia.model import POMDP

if TYPE_CHECKING:
    from vigia.decision.alpha import AlphaVectors
    from vigia.solvers.mdp import MDPSolution

_COMDP = {"MLS": MostLikelyState, "AV": action_voting, "QMDP": qmdp}

#: Every strategy name :func:`make_decisor` knows, in the order of tables.
STRATEGIES: tuple[str, ...] = (
    "OMNI", "MLS", "AV", "QMDP",
    "D-MLS", "D-AV", "D-QMDP", "A-MLS", "A-AV", "A-QMDP",
    "POLICY",
)


def make_decisor(name: str, model: POMDP, *, mdp: MDPSolution | None = None,
                 threshold: float | None = None, alpha: AlphaVectors | None = None
                 ) -> Decisor:
    """The decisor ``name`` for ``model``.

    ``mdp`` is the COMDP solution (solved here when omitted and needed); ``threshold`` is the
    normalized entropy K in [0, 1] of the D-/A- strategies; ``alpha`` the
    :class:`~vigia.decision.alpha.AlphaVectors` that POLICY acts by.
    """
    if name not in STRATEGIES:
        raise UnknownNameError("strategy", name, STRATEGIES)
    mode, _, inner = name.rpartition("-")
    if threshold is None and mode:
        raise ConfigError(f"{name} needs an entropy threshold K in [0, 1]")
    if threshold is not None and not mode:
        raise ConfigError(f"{name} takes no entropy threshold (only D-X and A-X do)")
    if name == "POLICY":
        if alpha is None:
            raise ConfigError("POLICY acts by alpha vectors: solve the model first (vigia "
                              "solve MODEL -o POLICY.alpha) and pass them as alpha")
        from vigia.decision.alpha import AlphaVectorPolicy

        return AlphaVectorPolicy(model, alpha)
    if mdp is None:
        from vigia.solvers.mdp import value_iteration

        mdp = value_iteration(model)
    if name == "OMNI":
        return Omniscient(model, mdp)
    base = _COMDP[inner](model, mdp)
    if not mode:
        return base
    assert threshold is not None
    return DualMode(model, base, mdp.policy, threshold, "state" if mode == "D" else "action")

__all__ = [
    "STRATEGIES",
    "TIE_TOLERANCE",
    "BeliefWeightedScore",
    "Decision",
    "Decisor",
    "DualMode",
    "MostLikelyState",
    "Omniscient",
    "action_voting",
    "first_best",
    "make_decisor",
    "policy_votes",
    "qmdp",
]
