"""Solvers: from a model to a policy, apart from the decisors that act by it.

:func:`solve` runs a solver by name and returns what it found: ``"comdp"`` is value iteration on
the underlying MDP (:class:`MDPSolution`: the COMDP policy and its values, what MLS, AV, QMDP
and the D-/A- strategies act by); ``"hsvi"`` and ``"perseus"`` are point-based POMDP solvers
(:class:`~vigia.solvers.pointbased.PointBasedResult`, whose ``alpha`` POLICY acts by).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from vigia.errors import UnknownNameError
from vigia.model import POMDP
from vigia.solvers import pointbased
from vigia.solvers.mdp import MDPConvergenceWarning, MDPSolution, value_iteration
from vigia.solvers.pointbased import PointBasedResult

#: Every solver :func:`solve` knows, by name.
SOLVERS: dict[str, Callable[..., Any]] = {
    "comdp": value_iteration,
    "hsvi": lambda model, **options: pointbased.solve(model, solver="hsvi", **options),
    "perseus": lambda model, **options: pointbased.solve(model, solver="perseus", **options),
}


def solve(model: POMDP, solver: str = "comdp", **options: Any) -> MDPSolution | PointBasedResult:
    """Solve ``model`` with the solver named ``solver``; ``options`` are that solver's keywords
    (:func:`~vigia.solvers.mdp.value_iteration`, :func:`~vigia.solvers.pointbased.solve`)."""
    if solver not in SOLVERS:
        raise UnknownNameError("solver", solver, SOLVERS)
    return SOLVERS[solver](model, **options)


__all__ = ["SOLVERS", "MDPConvergenceWarning", "MDPSolution", "PointBasedResult", "solve",
           "value_iteration"]
