"""Decisors: from a belief to an action, with the reason (paper section 5.2).

:func:`make_decisor` builds any strategy of :data:`STRATEGIES` by name from what the model was
solved into (:func:`vigia.solvers.solve`); it never solves. :func:`solved_decisor` is the short
path of the command line and the supervisor: it solves what the strategy needs, then makes it.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

from vigia.core.alpha import AlphaVectors
from vigia.core.registry import Registry
from vigia.decision._comdp import (
    BeliefWeightedScore,
    MostLikelyState,
    action_voting,
    policy_votes,
    qmdp,
)
from vigia.decision.alpha import AlphaVectorPolicy
from vigia.decision.base import TIE_TOLERANCE, Decision, Decisor, ObservingDecisor, first_best
from vigia.decision.dual import DualMode
from vigia.errors import ConfigError
from vigia.model import POMDP
from vigia.solvers.mdp import MDPSolution, value_iteration

_COMDP = {"MLS": MostLikelyState, "AV": action_voting, "QMDP": qmdp}

#: Every strategy name :func:`make_decisor` knows, in the order of tables. (OMNI, the bound that
#: reads the true state, is the simulator's: :class:`vigia.sim.Omniscient`.)
STRATEGIES: tuple[str, ...] = (
    "MLS", "AV", "QMDP",
    "D-MLS", "D-AV", "D-QMDP", "A-MLS", "A-AV", "A-QMDP",
    "POLICY",
)


def _builtin(name: str, model: POMDP, *, mdp: MDPSolution | None = None,
             threshold: float | None = None, alpha: AlphaVectors | None = None) -> Decisor:
    mode, _, inner = name.rpartition("-")
    if threshold is None and mode:
        raise ConfigError(f"{name} needs an entropy threshold K in [0, 1]")
    if threshold is not None and not mode:
        raise ConfigError(f"{name} takes no entropy threshold (only D-X and A-X do)")
    if name == "POLICY":
        if alpha is None:
            raise ConfigError("POLICY acts by alpha vectors: solve the model first (vigia "
                              "solve MODEL -o POLICY.alpha) and pass them as alpha")
        return AlphaVectorPolicy(model, alpha)
    if mdp is None:
        raise ConfigError(f"{name} acts by the COMDP policy: solve it first "
                          "(vigia.solvers.solve(model, 'comdp')) and pass it as mdp")
    base = _COMDP[inner](model, mdp)
    if not mode:
        return base
    assert threshold is not None
    return DualMode(model, base, mdp.policy, threshold, "state" if mode == "D" else "action")


#: Every decision strategy by name: vigia's (:data:`STRATEGIES`), then plugins' (entry points of
#: group ``vigia.decisors``, each ``f(model, *, mdp, threshold, alpha) -> Decisor``).
DECISORS: Registry[Callable[..., Decisor]] = Registry(
    "strategy", "vigia.decisors", {name: partial(_builtin, name) for name in STRATEGIES})


def make_decisor(name: str, model: POMDP, *, mdp: MDPSolution | None = None,
                 threshold: float | None = None, alpha: AlphaVectors | None = None
                 ) -> Decisor:
    """The decisor ``name`` (of :data:`DECISORS`) for ``model``.

    ``mdp`` is the COMDP solution the COMDP strategies act by (``solve(model, "comdp")``);
    ``threshold`` is the normalized entropy K in [0, 1] of the D-/A- strategies; ``alpha`` the
    :class:`~vigia.core.alpha.AlphaVectors` that POLICY acts by.
    """
    if name == "OMNI":
        raise ConfigError("OMNI reads the true state, which only a simulator knows: it is the "
                          "simulator's oracle (vigia.sim.Omniscient), not a decisor")
    return DECISORS[name](model, mdp=mdp, threshold=threshold, alpha=alpha)


def solved_decisor(name: str, model: POMDP, *, threshold: float | None = None,
                   alpha: AlphaVectors | None = None) -> Decisor:
    """:func:`make_decisor` after solving the COMDP by value iteration (for every strategy but
    POLICY, which acts by ``alpha``): the short path for the command line and a supervisor built
    from a config."""
    if name != "OMNI":
        DECISORS[name]  # an unknown name fails before the solve
    mdp = None if name in ("POLICY", "OMNI") else value_iteration(model)
    return make_decisor(name, model, mdp=mdp, threshold=threshold, alpha=alpha)


__all__ = [
    "DECISORS",
    "STRATEGIES",
    "TIE_TOLERANCE",
    "AlphaVectorPolicy",
    "BeliefWeightedScore",
    "Decision",
    "Decisor",
    "DualMode",
    "MostLikelyState",
    "ObservingDecisor",
    "action_voting",
    "first_best",
    "make_decisor",
    "policy_votes",
    "qmdp",
    "solved_decisor",
]
