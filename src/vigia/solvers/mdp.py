"""Value iteration on the completely observable MDP under a POMDP (the paper's COMDP).

The COMDP drops the observations: its optimal values ``V(s)``, action values ``Q(a, s)`` and
policy are what MLS, AV, QMDP and the omniscient bound read. The stopping rule bounds the error:
with ``d = V_{k+1} - V_k`` and discount ``g < 1``, the optimal values lie in
``V_{k+1} + g/(1-g) [min d, max d]`` (MacQueen's bounds), so the midpoint of that interval is
returned with ``error_bound = g/(1-g) (max d - min d) / 2`` and iteration stops once that is at
most ``epsilon``. Rounding sets a floor under any bound, about ``eps |V| / (1-g)`` with ``eps``
the float64 precision (it matters for discounts near 1, such as 0.99999): ``error_bound``
includes it, so it can exceed ``epsilon`` there. Sparse models stay sparse: the transitions of
all actions are stacked into one ``(A*S, S)`` CSR matrix, and each sweep is one product.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from vigia.core.decision import first_best
from vigia.errors import VigiaError
from vigia.model import POMDP

#: Relative rounding error per sweep, compounded by ``1 / (1 - g)`` into the error bound.
ROUNDING = 8 * np.finfo(np.float64).eps
#: With discount 1 there is no contraction; value iteration stops here at the latest.
UNDISCOUNTED_ITERATION_CAP = 10_000


class MDPConvergenceWarning(UserWarning):
    """Value iteration on an undiscounted model hit its iteration cap: the values returned are
    those of that finite horizon, not of the infinite one."""


@dataclass(frozen=True)
class MDPSolution:
    """The COMDP's values ``V (S,)``, action values ``Q (A, S)`` and greedy ``policy (S,)``.

    ``error_bound`` bounds ``max_s |V(s) - V*(s)|`` (``inf`` where no bound is known: discount 1);
    ``Q`` is within ``discount * error_bound`` of the optimal action values.
    """

    V: np.ndarray
    Q: np.ndarray
    policy: np.ndarray
    iterations: int
    error_bound: float
    discount: float


def _stacked_transitions(model: POMDP) -> np.ndarray | sp.csr_array:
    if model.is_sparse:
        return sp.csr_array(sp.vstack([sp.csr_array(t) for t in model.T], format="csr"))
    return np.concatenate([model.dense_T(a) for a in range(model.num_actions)], axis=0)


def value_iteration(model: POMDP, *, epsilon: float = 1e-6,
                    max_iterations: int | None = None) -> MDPSolution:
    """Solve the COMDP of ``model`` to within ``epsilon`` of the optimal values.

    For discount ``g < 1`` the number of sweeps is bounded by theory and ``max_iterations`` is
    only a safety cap. For ``g = 1`` there is no error bound: iteration stops when no value
    changes by more than ``epsilon`` in a sweep (``error_bound`` is then ``inf``) or after
    ``max_iterations`` (default :data:`UNDISCOUNTED_ITERATION_CAP`) with an
    :class:`MDPConvergenceWarning`. Ties in the policy go to the lowest action index.
    """
    S, A = model.num_states, model.num_actions
    P = _stacked_transitions(model)
    return iterate_values(model.R, lambda V: (P @ V).reshape(A, S), float(model.discount),
                          epsilon=epsilon, max_iterations=max_iterations, source=model.source)


def iterate_values(R: np.ndarray, expect: Callable[[np.ndarray], np.ndarray], g: float, *,
                   epsilon: float = 1e-6, max_iterations: int | None = None,
                   source: str = "<model>") -> MDPSolution:
    """Value iteration given ``R (A, S)`` and ``expect(V) = (A, S)`` of ``E[V(s') | s, a]``:
    the flat COMDP's and the factored one's (:mod:`vigia.solvers.factored`) one loop."""
    if not epsilon > 0:
        raise VigiaError(f"epsilon must be positive, not {epsilon!r}")
    S = R.shape[1]
    if max_iterations is None:
        max_iterations = UNDISCOUNTED_ITERATION_CAP if g >= 1.0 else 10**7
    V = np.zeros(S)
    error_bound = np.inf
    iterations = 0
    while iterations < max_iterations:
        iterations += 1
        new = (R + g * expect(V)).max(axis=0)
        d = new - V
        V = new
        if g < 1.0:
            low, high = float(d.min()), float(d.max())
            error_bound = g / (1.0 - g) * (high - low) / 2.0
            if error_bound <= epsilon:
                V = V + g / (1.0 - g) * (low + high) / 2.0
                error_bound += ROUNDING * float(np.abs(V).max()) / (1.0 - g)
                break
        elif float(np.abs(d).max()) <= epsilon:
            break
    else:
        if g < 1.0:
            raise VigiaError(
                f"{source}: value iteration did not reach epsilon={epsilon:g} in "
                f"{max_iterations} sweeps (bound {error_bound:.3g}); raise max_iterations"
            )
        warnings.warn(
            f"{source}: discount 1 and values still changing after {max_iterations} "
            f"sweeps: the values are those of a horizon of {max_iterations} steps (the infinite-"
            "horizon total reward may be unbounded); use a discount below 1 for a bound",
            MDPConvergenceWarning, stacklevel=3,
        )
    Q = R + g * expect(V)
    policy = first_best(Q, axis=0).astype(np.int64)
    return MDPSolution(V, Q, policy, iterations, float(error_bound if g < 1.0 else np.inf), g)
