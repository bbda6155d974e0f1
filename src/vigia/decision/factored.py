"""Decisors on factored beliefs (:class:`~vigia.belief.factored.FactoredBelief`): MLS, QMDP,
POLICY, for models too large for the flat path.

- **MLS** acts by the COMDP policy in the most likely joint state. That state is the max-product
  of the belief: with a product of cluster tables, each cluster's most likely assignment (exact
  for the exact joint, the mode of the projection otherwise). The policy comes from the whole
  model's COMDP solved on tensors (:func:`~vigia.solvers.factored.factored_comdp`) while it has
  at most :data:`~vigia.solvers.factored.VALUE_LIMIT` states. Past that, from the COMDP of the
  *sub-model* of the state's non-nominal components and their parents, the others held nominal
  and assumed to stay so: the robot's components are independent but for a few ``given``
  conditions, and exceptions are rare, so this is the COMDP of the problems at hand (solved
  once per set of problems and kept).
- **QMDP** scores each action by ``E_b[Q(s, a)]`` (the joint, or the clusters' product,
  contracted with the action-value tensor) while the value function fits; **POLICY** by the
  best alpha vector, while the flat model compiles (its alpha vectors are over flat states).
- Past their limits both fall back to MLS above, and say so in every reason.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from vigia.belief.factored import FactoredBelief, FactoredFilter, _einsum
from vigia.decision.base import Decision, Decisor, first_best
from vigia.errors import ConfigError, MemoryBudgetError, UnknownNameError
from vigia.solvers.factored import VALUE_LIMIT, factored_comdp
from vigia.solvers.mdp import MDPSolution

if TYPE_CHECKING:
    from vigia.core.alpha import AlphaVectors

#: The strategies :func:`make_factored_decisor` builds.
FACTORED_STRATEGIES = ("MLS", "QMDP", "POLICY")


def _flat_index(sizes: tuple[int, ...], values: tuple[int, ...]) -> int:
    index, stride = 0, 1
    for K, v in zip(sizes, values, strict=True):
        index += v * stride
        stride *= K
    return index


class FactoredMLS(Decisor):
    """MLS on a factored belief: the COMDP action of the max-product joint state."""

    name = "MLS"

    def __init__(self, filter: FactoredFilter, *, limit: int = VALUE_LIMIT,
                 note: str = "") -> None:
        self.filter, self.model, self.note = filter, filter.model, note
        self.limit = limit
        self.whole: MDPSolution | None = None
        if self.model.num_states <= limit:
            self.whole = factored_comdp(self.model, filter.laws, limit=limit)
        self._sub: dict[tuple[int, ...], MDPSolution] = {}

    def policy(self, values: tuple[int, ...]) -> tuple[int, str]:
        """The COMDP action in the joint state ``values``, and where it came from."""
        sizes = self.filter.sizes
        if self.whole is not None:
            return int(self.whole.policy[_flat_index(sizes, values)]), "COMDP"
        active = {k for k, v in enumerate(values) if v}
        free = set(active)
        for per_action in self.filter.laws.transitions:
            for k in active:
                free |= set(per_action[k].scope)
        if math.prod(sizes[k] for k in free) > self.limit:
            free = active
        key = tuple(sorted(free))
        solution = self._sub.get(key)
        if solution is None:
            fixed = {k: v for k, v in enumerate(values) if k not in free}
            try:
                solution = factored_comdp(self.model, self.filter.laws, free=key, fixed=fixed,
                                          limit=self.limit)
            except MemoryBudgetError as error:
                raise ConfigError(f"MLS: {error}") from None
            self._sub[key] = solution
        sub = _flat_index(tuple(sizes[k] for k in key), tuple(values[k] for k in key))
        return int(solution.policy[sub]), f"COMDP of the sub-model over {len(key)} components"

    def decide(self, belief: FactoredBelief) -> Decision:  # type: ignore[override]
        p, values = belief.best(1)[0]
        a, source = self.policy(values)
        state = self.filter.state_name(values)
        return Decision(a, self.name,
                        f"{self.note}most likely state {state} (p={p:.3g}): {source} policy "
                        f"{self.model.actions[a]}", {"state": state, "probability": p})


def expectation(belief: FactoredBelief, tensors: np.ndarray) -> np.ndarray:
    """``E_b[W]`` for each leading index of ``tensors (N, K_1, ..., K_n)``."""
    n = tensors.ndim - 1
    ops = [(tensors, ["row", *range(n)])]
    ops += [(t, list(c)) for c, t in zip(belief.clusters, belief.tables, strict=True)]
    return _einsum(ops, ["row"])


class FactoredScore(Decisor):
    """The action of the best score ``E_b[W_i]``: QMDP with ``W`` the COMDP's action values,
    POLICY with ``W`` the alpha vectors (then the best vector's action)."""

    def __init__(self, name: str, filter: FactoredFilter, weights: np.ndarray,
                 actions: np.ndarray, label: str) -> None:
        self.name, self.filter, self.label = name, filter, label
        self.model = filter.model
        self.tensors = weights.reshape(weights.shape[0], *filter.sizes, order="F")
        self.actions = actions

    def decide(self, belief: FactoredBelief) -> Decision:  # type: ignore[override]
        scores = expectation(belief, self.tensors)
        best = int(first_best(scores))
        a = int(self.actions[best])
        names = self.model.actions
        numbers = ({self.label: dict(zip(names, scores.tolist(), strict=True))}
                   if self.label == "q" else {"value": float(scores[best])})
        return Decision(a, self.name, f"highest {self.label} {scores[best]:.4g} for {names[a]}",
                        numbers)


def make_factored_decisor(name: str, filter: FactoredFilter, *, alpha: AlphaVectors | None = None,
                          limit: int = VALUE_LIMIT) -> Decisor:
    """The decisor ``name`` (:data:`FACTORED_STRATEGIES`) on ``filter``'s beliefs, or MLS with
    the fallback named in its reasons where ``name``'s values do not fit; POLICY takes
    :class:`~vigia.core.alpha.AlphaVectors` of the compiled model as ``alpha``."""
    if name not in FACTORED_STRATEGIES:
        raise UnknownNameError("strategy on a factored belief", name, FACTORED_STRATEGIES)
    states = filter.model.num_states
    if name == "MLS":
        return FactoredMLS(filter, limit=limit)
    if name == "QMDP":
        if states <= limit:
            solution = factored_comdp(filter.model, filter.laws, limit=limit)
            return FactoredScore("QMDP", filter, solution.Q,
                                 np.arange(len(filter.model.actions)), "q")
        note = f"QMDP's values do not fit ({states:.3g} states > {limit}), so MLS: "
        return FactoredMLS(filter, limit=limit, note=note)
    if alpha is None:
        raise ConfigError("POLICY acts by alpha vectors: solve the compiled model (vigia solve "
                          "MODEL -o POLICY.alpha) and pass them as alpha")
    vectors = alpha.vectors
    if vectors.shape[1] != states:
        raise ConfigError(f"POLICY: the alpha vectors are over {vectors.shape[1]} states, the "
                          f"model has {states}")
    return FactoredScore("POLICY", filter, vectors, alpha.actions, "value")
