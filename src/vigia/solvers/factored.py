"""The COMDP of a factored model, solved without its flat ``T``: value iteration on tensors.

Use it where the flat model does not compile but the value function still fits: ``V`` is a dense
tensor with one axis per component, and each backup ``E[V(s') | s, a]`` contracts one component's
local transition table at a time (:func:`vigia.belief.factored.backward`), so a sweep costs
``n`` passes over the ``prod K_k`` values per action instead of a ``S x S`` product. Expected
rewards come the same way from the reward rules' conditions. :func:`factored_comdp` solves the
whole model (while it has at most :data:`VALUE_LIMIT` states) or a *sub-model*: some components
free, the others held at given values and assumed to stay there (the fallback the factored
decisors use past the limit, see :mod:`vigia.decision.factored`). The result is an
:class:`~vigia.solvers.mdp.MDPSolution` over the free components' joint states, in the flat
model's order (first component least significant), so the whole model's solution equals
:func:`~vigia.solvers.mdp.value_iteration` on the compiled model.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

from vigia.belief.factored import Factor, LocalLaws, backward
from vigia.errors import MemoryBudgetError
from vigia.model.factored import AnyOf, Condition, FactoredModel, Literal
from vigia.solvers.mdp import MDPSolution, iterate_values

#: The most joint states whose value function :func:`factored_comdp` solves (2^16: a few
#: seconds on the generated 14-component model here; ``benchmarks/bench_factored.py``).
VALUE_LIMIT = 1 << 16
#: Up to this many joint states the backups use the (small) transition matrices, built from the
#: local tables: one product per sweep beats ``n`` contractions (a sub-model of a few problems
#: is solved in about a millisecond).
DENSE_STATES = 1 << 10


def _matrix(factors: Sequence[Factor], sizes: Sequence[int]) -> np.ndarray:
    """``T[s, s']`` over the joint states in the flat order, from the local tables."""
    states = math.prod(sizes)
    grid = np.indices(tuple(sizes)).reshape(len(sizes), states, order="F")
    T = np.ones((states, 1))
    for f in reversed(factors):
        local = f.table[tuple(grid[k] for k in f.scope)]  # (states, K_k)
        T = (T[:, :, None] * local[:, None, :]).reshape(states, -1)
    return T


def _restricted(factor: Factor, free: Sequence[int], fixed: Mapping[int, int]) -> Factor:
    """``factor`` with the held components' axes set to their values, over free indices."""
    index = tuple(fixed[k] if k in fixed else slice(None) for k in factor.scope)
    table = factor.table[(*index, slice(None))]
    return Factor(tuple(free.index(k) for k in factor.scope if k not in fixed), table)


def _mask(model: FactoredModel, condition: Condition, free: Sequence[int],
          fixed: Mapping[int, int]) -> np.ndarray:
    """Where ``condition`` holds, broadcastable over the free components' axes."""
    sizes = [len(model.components[k].values) for k in free]
    names = {c.name: k for k, c in enumerate(model.components)}

    def value_is(k: int, v: int) -> np.ndarray:
        if k in fixed:
            return np.full([1] * len(free), fixed[k] == v)
        shape = [1] * len(free)
        shape[free.index(k)] = sizes[free.index(k)]
        return (np.arange(sizes[free.index(k)]) == v).reshape(shape)

    def literal(lit: Literal) -> np.ndarray:
        if lit.component is None:
            hit = np.ones([1] * len(free), dtype=bool)
            for k in range(len(model.components)):
                hit = hit & value_is(k, 0)
        else:
            k = names[lit.component]
            hit = value_is(k, model.components[k].value_index(lit.value))
        return ~hit if lit.negated else hit

    mask = np.ones([1] * len(free), dtype=bool)
    for test in condition:
        if isinstance(test, AnyOf):
            hit = np.zeros([1] * len(free), dtype=bool)
            for lit in test.literals:
                hit = hit | literal(lit)
            mask = mask & hit
        else:
            mask = mask & literal(test)
    return np.broadcast_to(mask, sizes)


def factored_comdp(model: FactoredModel, laws: LocalLaws | None = None, *,
                   free: Sequence[int] | None = None, fixed: Mapping[int, int] | None = None,
                   epsilon: float = 1e-6, limit: int = VALUE_LIMIT) -> MDPSolution:
    """The COMDP's values, action values and policy over the joint states of the ``free``
    components (default: all), the others held at ``fixed`` (default: nominal) and assumed to
    persist. Raises :class:`~vigia.errors.MemoryBudgetError` above ``limit`` joint states."""
    laws = laws or LocalLaws(model)
    n = len(model.components)
    free = list(range(n)) if free is None else sorted(free)
    fixed = {k: (fixed or {}).get(k, 0) for k in range(n) if k not in free}
    sizes = [len(model.components[k].values) for k in free]
    states = math.prod(sizes)
    if states > limit:
        raise MemoryBudgetError(
            f"{model.source}: the COMDP over {len(free)} components has {states:.4g} joint states, "
            f"over the limit of {limit} for a dense value function; solve a sub-model (fewer "
            "free components) or use MLS, which does")
    factors = [[_restricted(laws.transitions[a][k], free, fixed) for k in free]
               for a in range(len(model.actions))]
    R = np.zeros((len(model.actions), states))
    for a, action in enumerate(model.actions):
        total = np.zeros(sizes)
        for rule in model.rewards:
            if rule.actions is not None and action not in rule.actions:
                continue
            term = _mask(model, rule.start, free, fixed).astype(np.float64)
            if rule.end:
                term = term * backward(
                    np.asarray(_mask(model, rule.end, free, fixed), dtype=np.float64, order="C"),
                    factors[a])
            total = total + rule.value * term
        R[a] = total.ravel(order="F")

    if states <= DENSE_STATES:
        stacked = np.concatenate([_matrix(f, sizes) for f in factors])

        def expect(V: np.ndarray) -> np.ndarray:
            return (stacked @ V).reshape(len(factors), states)
    else:
        def expect(V: np.ndarray) -> np.ndarray:
            tensor = np.asarray(V.reshape(sizes, order="F"), order="C")
            return np.stack([backward(tensor, f).ravel(order="F") for f in factors])

    return iterate_values(R, expect, float(model.discount), epsilon=epsilon,
                          source=model.source)
