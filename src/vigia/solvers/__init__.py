"""Solvers: from a model to a policy, apart from the decisors that act by it.

:func:`solve` runs a solver by name and returns what it found: ``"comdp"`` is value iteration on
the underlying MDP (:class:`MDPSolution`: the COMDP policy and its values, what MLS, AV, QMDP
and the D-/A- strategies act by); ``"hsvi"`` and ``"perseus"`` are point-based POMDP solvers
(:class:`~vigia.solvers.pointbased.PointBasedResult`, whose ``alpha`` POLICY acts by).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from vigia.core.registry import Registry
from vigia.model import POMDP
from vigia.solvers.mdp import MDPConvergenceWarning, MDPSolution, value_iteration
from vigia.solvers.pointbased import PointBasedResult
from vigia.solvers.pointbased import solve as point_based

#: Every solver :func:`solve` knows, by name: vigia's, then plugins' (entry points of group
#: ``vigia.solvers``, each ``f(model, **options)`` returning what it solved).
SOLVERS: Registry[Callable[..., Any]] = Registry("solver", "vigia.solvers", {
    "comdp": value_iteration,
    "hsvi": lambda model, **options: point_based(model, solver="hsvi", **options),
    "perseus": lambda model, **options: point_based(model, solver="perseus", **options),
})


def solve(model: POMDP, solver: str = "comdp", **options: Any) -> MDPSolution | PointBasedResult:
    """Solve ``model`` with the solver named ``solver``; ``options`` are that solver's keywords
    (:func:`~vigia.solvers.mdp.value_iteration`, :func:`~vigia.solvers.pointbased.solve`)."""
    return SOLVERS[solver](model, **options)


__all__ = ["SOLVERS", "MDPConvergenceWarning", "MDPSolution", "PointBasedResult", "solve",
           "value_iteration"]
