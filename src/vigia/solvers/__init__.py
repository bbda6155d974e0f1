"""Solvers: value iteration on the COMDP (:mod:`vigia.solvers.mdp`) and point-based POMDP
solvers (:mod:`vigia.solvers.pointbased`)."""

from vigia.solvers.mdp import MDPConvergenceWarning, MDPSolution, value_iteration

__all__ = ["MDPConvergenceWarning", "MDPSolution", "value_iteration"]
