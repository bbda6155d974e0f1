"""Belief updates on a factored model that never build the flat ``T`` or ``O``.

Use it where the flat model is too large (a model with more components than the paper's seven),
or to keep a belief per component. The transition is in product form: each component's next value
given its *parents* (itself and the components its rules' ``given`` conditions name), one local
table per component and action; each observation component's likelihood is a local table over
the components its rules and noisy-OR causes name. A belief is a product of *cluster* tables:

- **exact**: one cluster holding every component, the joint as a tensor (axis ``k`` is component
  ``k``; raveled in Fortran order it is the flat model's belief, index for index). Each update
  contracts one component's table at a time (``n`` passes over ``prod K_k`` numbers) and
  multiplies in the observation tables. Chosen while the joint has at most
  :data:`EXACT_LIMIT` states.
- **projected** (Boyen and Koller, UAI 1998): a product of small clusters (by default the
  groups of components that transition rules tie together, else one per component). The
  prediction gives each cluster's exact marginal under the product; the observation is
  conditioned on exactly with a junction tree over the cluster and likelihood tables, and the
  posterior is projected back onto the clusters' marginals. Where the junction tree's largest
  clique would exceed :data:`CLIQUE_LIMIT` entries, the likelihoods are instead conditioned on one
  at a time, each followed by a projection (assumed-density filtering), and
  :attr:`FactoredFilter.method` says so.

Observations are values per observation component (``fired`` names for binary monitors), never a
joint index, so a model with 60 monitors is fine.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Hashable, Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from vigia.errors import ImpossibleObservationError, ModelError, UnknownNameError, VigiaError
from vigia.model.factored import (
    NOMINAL,
    AnyOf,
    Condition,
    FactoredModel,
    Literal,
    NoisyOr,
)

#: The most joint states the automatic choice keeps exactly; above it the belief is projected.
#: Measured here (2 shared cores): an exact update costs about 0.45 us of CPU per joint state
#: (0.26 s at 589,824 states, 11.5 s and a 648 MiB peak at 14 million), so memory would allow
#: some 2^27 states but a supervision step would not: 2^16 is about 30 ms.
EXACT_LIMIT = 1 << 16
#: The largest clique (entries) a projected update's junction tree may build; above it the
#: likelihoods are conditioned on one by one.
CLIQUE_LIMIT = 1 << 16
#: The most entries one local table may hold (a rule naming ``nominal`` makes every component a
#: parent: that needs the flat model).
TABLE_LIMIT = 1 << 22
#: The largest cluster (joint states) the automatic clustering builds.
CLUSTER_LIMIT = 64


@dataclass(frozen=True, eq=False)
class Factor:
    """A local table: ``table`` has one axis per component of ``scope`` (ascending), then, for a
    transition or observation law, one for the child's value."""

    scope: tuple[int, ...]
    table: np.ndarray


def _scope(model: FactoredModel, condition: Condition) -> set[int]:
    """The components ``condition`` reads (every one where it names ``nominal``)."""
    names = {c.name: k for k, c in enumerate(model.components)}
    found: set[int] = set()
    for test in condition:
        for lit in test.literals if isinstance(test, AnyOf) else (test,):
            if lit.component is None:
                return set(range(len(model.components)))
            found.add(names[lit.component])
    return found


def _holds(model: FactoredModel, condition: Condition, scope: Sequence[int],
           grid: np.ndarray) -> np.ndarray:
    """``(P,)`` bool: where ``condition`` holds on the assignments ``grid`` ``(len(scope), P)``."""
    axis = {k: i for i, k in enumerate(scope)}
    names = {c.name: k for k, c in enumerate(model.components)}

    def literal(lit: Literal) -> np.ndarray:
        if lit.component is None:
            hit = ~grid.any(axis=0)
        else:
            k = names[lit.component]
            hit = grid[axis[k]] == model.components[k].value_index(lit.value)
        return ~hit if lit.negated else hit

    mask = np.ones(grid.shape[1], dtype=bool)
    for test in condition:
        if isinstance(test, AnyOf):
            mask &= np.logical_or.reduce([literal(lit) for lit in test.literals])
        else:
            mask &= literal(test)
    return mask


def _grid(sizes: Sequence[int]) -> np.ndarray:
    """``(len(sizes), prod sizes)``: every assignment, the last axis varying fastest."""
    return np.indices(tuple(sizes)).reshape(len(sizes), -1)


class LocalLaws:
    """The local tables of a :class:`FactoredModel`: per action, one transition factor per
    component and one likelihood factor per observable observation component."""

    def __init__(self, model: FactoredModel) -> None:
        self.model = model
        self.sizes = tuple(len(c.values) for c in model.components)
        self.transitions = tuple(tuple(self._transition(a, k) for k in range(len(self.sizes)))
                                 for a in model.actions)
        self.observations = tuple(
            tuple(self._observation(a, j) for j in range(len(model.observation_components)))
            for a in model.actions)

    def _table_grid(self, scope: Sequence[int], what: str) -> np.ndarray:
        entries = math.prod(self.sizes[k] for k in scope)
        if entries > TABLE_LIMIT:
            raise ModelError(
                f"{self.model.source}: {what} depends on {len(scope)} components ({entries} "
                f"joint values), over the factored engine's {TABLE_LIMIT}; name fewer "
                "components in its conditions (a 'nominal' condition names them all)")
        return _grid([self.sizes[k] for k in scope])

    def _transition(self, action: str, k: int) -> Factor:
        model, comp = self.model, self.model.components[k]
        rules = [r for r in model.transitions
                 if r.component == comp.name and (r.actions is None or action in r.actions)]
        scope = tuple(sorted({k}.union(*(_scope(model, r.given) for r in rules))))
        grid = self._table_grid(scope, f"the transition of {comp.name} under {action}")
        own = grid[scope.index(k)]
        P = np.zeros((grid.shape[1], len(comp.values)))
        P[np.arange(grid.shape[1]), own] = 1.0  # persistence
        for rule in rules:
            rows = _holds(model, rule.given, scope, grid)
            P[rows] = rule.table[own[rows]] if rule.table.ndim == 2 else rule.table
        return Factor(scope, P.reshape(*(self.sizes[i] for i in scope), len(comp.values)))

    def _observation(self, action: str, j: int) -> Factor | None:
        model, comp = self.model, self.model.observation_components[j]
        if comp.name not in model.observable.get(action, ()):
            return None  # eq. 5: absent with probability 1
        rules = [r for r in model.observations
                 if r.component == comp.name and (r.actions is None or action in r.actions)]
        scope: set[int] = set()
        for r in rules:
            scope |= _scope(model, r.given)
            if isinstance(r.law, NoisyOr):
                scope |= _scope(model, tuple(c for c, _ in r.law.causes))
        ordered = tuple(sorted(scope))
        grid = self._table_grid(ordered, f"the law of {comp.name} under {action}")
        Q = np.full((grid.shape[1], len(comp.values)), np.nan)
        for rule in rules:
            rows = _holds(model, rule.given, ordered, grid)
            if isinstance(rule.law, NoisyOr):
                quiet = np.full(grid.shape[1], 1.0 - rule.law.leak)
                for cause, p in rule.law.causes:
                    quiet[_holds(model, (cause,), ordered, grid)] *= 1.0 - p
                Q[rows, 0], Q[rows, 1] = quiet[rows], 1.0 - quiet[rows]
            else:
                Q[rows] = rule.law
        unset = np.flatnonzero(np.isnan(Q[:, 0]))
        if unset.size:
            state = {model.components[k].name: model.components[k].values[int(v)]
                     for k, v in zip(ordered, grid[:, unset[0]], strict=True)}
            raise ModelError(
                f"{model.source}: {comp.name} is observable under {action} but no observation "
                f"rule covers the next states with {state or 'any value'}; add a rule "
                f"'observation: {comp.name} : {action} : ...' without a condition")
        return Factor(ordered, Q.reshape(*(self.sizes[i] for i in ordered), len(comp.values)))

    def parents(self, a: int, k: int) -> tuple[int, ...]:
        return self.transitions[a][k].scope


def _einsum(operands: Sequence[tuple[np.ndarray, Sequence[Hashable]]],
            out: Sequence[Hashable]) -> np.ndarray:
    """``np.einsum`` with any hashable axis labels (numpy's own allow 52)."""
    ids: dict[Hashable, int] = {}
    args: list[object] = []
    for array, labels in operands:
        args += [array, [ids.setdefault(label, len(ids)) for label in labels]]
    args.append([ids[label] for label in out])
    return np.einsum(*args)


def _order(members: Sequence[int], factors: Sequence[Factor]) -> list[int] | None:
    """``members`` with every component before its parents (other than itself), or ``None``
    where parents form a cycle."""
    inside = set(members)
    needers = {j: {k for k in members if j in factors[k].scope and k != j} for j in members}
    done: list[int] = []
    pending = list(members)
    while pending:
        ready = [k for k in pending if not (needers[k] - set(done))]
        if not ready:
            return None
        done.append(ready[0])
        pending.remove(ready[0])
    if any(set(factors[k].scope) - inside for k in members):
        raise VigiaError("a component's parents lie outside its cluster")
    return done


def _laid_out(factor: Factor, members: Sequence[int], extra: int) -> np.ndarray:
    """``factor.table`` viewed over the axes ``members`` (sorted; ones where the factor does not
    depend on one) and a last axis for the child's value; ``extra`` is that axis's size."""
    shape = [factor.table.shape[factor.scope.index(k)] if k in factor.scope else 1
             for k in members]
    return factor.table.reshape(*shape, extra)


def forward(table: np.ndarray, members: Sequence[int], factors: Sequence[Factor],
            order: Sequence[int] | None = None) -> np.ndarray:
    """``sum_x table(x) prod_k P_k(y_k | x_pa(k))`` over the components ``members`` (the axes of
    ``table``, parents inside ``members``): one factor at a time, each component before its
    parents, so that every factor reads its parents' old values from the table itself.
    ``order`` is :func:`_order`'s, where the caller keeps it."""
    order = _order(members, factors) if order is None else order
    if order is None:
        return _general(table, [("old", k) for k in members], [("new", k) for k in members],
                        [factors[k] for k in members])
    for k in order:
        i, factor = members.index(k), factors[k]
        K = factor.table.shape[-1]
        if factor.scope == (k,):
            pre = int(np.prod(table.shape[:i]))
            moved = np.matmul(factor.table.T, table.reshape(pre, table.shape[i], -1))
            table = moved.reshape(*table.shape[:i], K, *table.shape[i + 1:])
        else:
            joint = table[..., None] * _laid_out(factor, members, K)
            table = np.moveaxis(joint.sum(axis=i), -1, i)
    return np.asarray(table, order="C")


def backward(values: np.ndarray, factors: Sequence[Factor]) -> np.ndarray:
    """``E[values(y) | x] = sum_y prod_k P_k(y_k | x_pa(k)) values(y)`` over every component (the
    axes of ``values``): the COMDP's expectation without a flat ``T``; each component after its
    parents, so that every factor finds its parents' old values in place."""
    n = values.ndim
    members = list(range(n))
    order = _order(members, factors)
    if order is None:
        return _general(values, [("new", k) for k in members], [("old", k) for k in members],
                        factors)
    for k in reversed(order):
        factor = factors[k]
        if factor.scope == (k,):
            pre = int(np.prod(values.shape[:k]))
            values = np.matmul(factor.table, values.reshape(pre, values.shape[k], -1)
                               ).reshape(values.shape)
        else:
            moved = np.expand_dims(np.moveaxis(values, k, -1), k)
            values = (moved * _laid_out(factor, members, factor.table.shape[-1])).sum(axis=-1)
    return np.asarray(values, order="C")


def _general(table: np.ndarray, labels: list[Hashable], out: list[Hashable],
             factors: Sequence[Factor]) -> np.ndarray:
    """``forward`` or ``backward`` in one contraction, for parents that form a cycle."""
    ops = [(table, labels)]
    ops += [(f.table, [*(("old", p) for p in f.scope), ("new", k)])
            for k, f in zip((lab[1] for lab in labels), factors, strict=True)]  # type: ignore[index]
    return _einsum(ops, out)


# -- the junction tree of a projected update -------------------------------------------------


class JunctionTree:
    """Exact marginals of a product of small tables over discrete variables, by elimination.

    Built once per scope pattern (an action's); :meth:`calibrate` then takes the tables. Cliques
    come from eliminating variables in min-fill order: clique ``i`` holds its variable and that
    variable's neighbours at the time, and passes a message to the clique of the first of those
    neighbours eliminated after it. Every table and message over a sorted set of variables is a
    view of any clique's sorted layout (ones where it does not depend on a variable), so the
    passes are products and sums in numpy, without transposes.
    """

    def __init__(self, sizes: Sequence[int], scopes: Sequence[Sequence[int]]) -> None:
        variables = sorted({v for s in scopes for v in s})
        adjacent: dict[int, set[int]] = {v: set() for v in variables}
        for s in scopes:
            for v in s:
                adjacent[v] |= set(s) - {v}
        order: list[int] = []
        cliques: list[tuple[int, ...]] = []
        left = set(variables)

        def fill(v: int) -> tuple[int, int, int]:
            nb = adjacent[v] & left
            return sum(1 for a in nb for b in nb if a < b and b not in adjacent[a]), len(nb), v

        while left:
            v = min(left, key=fill)
            nb = adjacent[v] & left
            for a in nb:
                adjacent[a] |= nb - {a}
            left.remove(v)
            order.append(v)
            cliques.append(tuple(sorted(nb | {v})))
        position = {v: i for i, v in enumerate(order)}
        self.variables, self.cliques, self.sizes = order, cliques, tuple(sizes)
        #: The clique each clique sends its message to (``-1``: a root).
        self.parent = [min((position[u] for u in c if u != order[i]), default=-1)
                       for i, c in enumerate(cliques)]
        self.children: list[list[int]] = [[] for _ in cliques]
        for i, p in enumerate(self.parent):
            if p >= 0:
                self.children[p].append(i)
        #: The clique each table is multiplied into: that of its first variable eliminated.
        self.home = [min(position[v] for v in s) if s else -1 for s in scopes]
        self.scopes = [tuple(s) for s in scopes]
        self.largest = max((math.prod(sizes[v] for v in c) for c in cliques), default=1)
        self._assigned: list[list[tuple[int, tuple[int, ...]]]] = [[] for _ in cliques]
        for t, (scope, home) in enumerate(zip(self.scopes, self.home, strict=True)):
            if home >= 0:
                self._assigned[home].append((t, self._shape(home, scope)))
        self._sep = [tuple(v for v in c if v != order[i]) for i, c in enumerate(cliques)]
        #: Where each axis of clique i's layout is in a child's message, and in its own down one.
        self._from_child = [{c: self._where(i, self._sep[c]) for c in self.children[i]}
                            for i in range(len(cliques))]
        self._down_at = [self._where(i, self._sep[i]) for i in range(len(cliques))]
        self._ones = [np.ones([1] * len(c)) for c in cliques]
        self._own_axis = [c.index(order[i]) for i, c in enumerate(cliques)]
        #: The axes of the parent's layout a message to clique ``c`` sums out.
        self._to_child = [self._axes(p, self._sep[c]) if p >= 0 else ()
                          for c, p in enumerate(self.parent)]
        self._need: dict[tuple[int, ...], set[int]] = {}

    def _needed(self, wanted: tuple[int, ...]) -> set[int]:
        """The cliques on the way from a root to each wanted one."""
        need = self._need.get(wanted)
        if need is None:
            need = set(wanted)
            for i in wanted:
                p = self.parent[i]
                while p >= 0 and p not in need:
                    need.add(p)
                    p = self.parent[p]
            self._need[wanted] = need
        return need

    def _shape(self, i: int, scope: Sequence[int]) -> tuple[int, ...]:
        return tuple(self.sizes[v] if v in scope else 1 for v in self.cliques[i])

    def _where(self, i: int, scope: Sequence[int]) -> tuple[int, ...]:
        return tuple(scope.index(v) if v in scope else -1 for v in self.cliques[i])

    @staticmethod
    def _view(message: np.ndarray, where: tuple[int, ...]) -> np.ndarray:
        """A message over a sorted scope in a clique's layout (its size-1 axes stay 1)."""
        return message.reshape([message.shape[x] if x >= 0 else 1 for x in where])

    def _axes(self, i: int, keep: Sequence[int]) -> tuple[int, ...]:
        return tuple(x for x, v in enumerate(self.cliques[i]) if v not in keep)

    def calibrate(self, tables: Sequence[np.ndarray], wanted: Sequence[int]
                  ) -> tuple[dict[int, np.ndarray], float]:
        """The marginal (unnormalized, in the clique's layout) of each clique in ``wanted``,
        and the total: the sum of the product of all ``tables``."""
        total = 1.0
        for table, home in zip(tables, self.home, strict=True):
            if home < 0:
                total *= float(table)
        count = len(self.cliques)
        base: list[np.ndarray] = [self._ones[i] for i in range(count)]
        up: list[np.ndarray] = list(base)
        for i in range(count):  # elimination order: children come first
            here = base[i]
            for t, shape in self._assigned[i]:
                here = here * tables[t].reshape(shape)
            base[i] = here
            for c, where in self._from_child[i].items():
                here = here * self._view(up[c], where)
            up[i] = here.sum(axis=self._own_axis[i])
            if self.parent[i] < 0:
                total *= float(up[i])
        need = self._needed(tuple(wanted))
        beliefs: dict[int, np.ndarray] = {}
        for i in reversed(range(count)):  # parents first
            if i not in need:
                continue
            kids = self._from_child[i]
            inner = base[i]
            if self.parent[i] >= 0:
                inner = inner * self._view(beliefs.pop(-1 - i), self._down_at[i])
            for c in kids:
                if c in need:
                    others = inner
                    for o, where in kids.items():
                        if o != c:
                            others = others * self._view(up[o], where)
                    beliefs[-1 - c] = np.sum(others, axis=self._to_child[c])
            if i in wanted:
                full = inner
                for c, where in kids.items():
                    full = full * self._view(up[c], where)
                beliefs[i] = full
        return {i: beliefs[i] for i in wanted}, total


# -- beliefs and the filter ---------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class FactoredBelief:
    """A belief as a product of cluster tables: ``tables[c]`` has one axis per component of
    ``clusters[c]`` (ascending) and sums to 1. One cluster of every component is the exact
    joint."""

    clusters: tuple[tuple[int, ...], ...]
    tables: tuple[np.ndarray, ...]

    @property
    def exact(self) -> bool:
        return len(self.clusters) == 1

    def joint(self) -> np.ndarray:
        """The flat belief ``(S,)`` in the flat model's order (small models only)."""
        n = sum(len(c) for c in self.clusters)
        labels = [[("x", k) for k in c] for c in self.clusters]
        tensor = _einsum(list(zip(self.tables, labels, strict=True)), [("x", k) for k in range(n)])
        return tensor.ravel(order="F")

    def best(self, count: int = 1) -> list[tuple[float, tuple[int, ...]]]:
        """The ``count`` most likely joint states, as (probability, value per component), best
        first: a beam over the clusters, exact for a product (ties: the lowest flat index)."""
        beam: list[tuple[float, tuple[int, ...]]] = [(1.0, ())]
        for table in self.tables:
            flat = table.ravel(order="F")  # the first component varies fastest, as in flat
            if count == 1:
                top = [int(np.argmax(flat))]
            elif count < flat.size:
                part = np.argpartition(-flat, count - 1)[:count]
                top = part[np.lexsort((part, -flat[part]))].tolist()
            else:
                top = np.argsort(-flat, kind="stable").tolist()
            beam = heapq.nlargest(count, ((p * float(flat[i]), (*picks, i))
                                          for p, picks in beam for i in top),
                                  key=lambda entry: entry[0])
        n = sum(len(c) for c in self.clusters)
        out = []
        for p, picks in beam:
            values = [0] * n
            for cluster, table, i in zip(self.clusters, self.tables, picks, strict=True):
                for k, v in zip(cluster, np.unravel_index(i, table.shape, order="F"),
                                strict=True):
                    values[k] = int(v)
            out.append((p, tuple(values)))
        return out

    def marginals(self) -> list[np.ndarray]:
        """``P(component k = v)`` for every component ``k``, in order."""
        out: list[np.ndarray] = [np.empty(0)] * sum(len(c) for c in self.clusters)
        for cluster, table in zip(self.clusters, self.tables, strict=True):
            if len(cluster) == 1:
                out[cluster[0]] = table
                continue
            for axis, k in enumerate(cluster):
                out[k] = table.sum(axis=tuple(i for i in range(table.ndim) if i != axis))
        return out


class FactoredFilter:
    """Belief updates for a :class:`FactoredModel` without its flat matrices.

    ``method`` is ``"auto"`` (exact while the joint has at most ``exact_limit`` states, else
    projected), ``"exact"`` or ``"projected"``; ``clusters`` (component names per cluster) sets a
    projected belief's clusters (default: :func:`default_clusters`); ``clique_limit`` its
    junction trees' largest clique (default :data:`CLIQUE_LIMIT`). :attr:`method` and
    :meth:`describe` say what was chosen. Observations are mappings (component name to value
    name) or the names of the fired binary components; components not named are absent.
    """

    def __init__(self, model: FactoredModel, *, method: str = "auto",
                 clusters: Sequence[Sequence[str]] | None = None,
                 exact_limit: int = EXACT_LIMIT, clique_limit: int = CLIQUE_LIMIT) -> None:
        if method not in ("auto", "exact", "projected"):
            raise VigiaError(f"method must be 'auto', 'exact' or 'projected', not {method!r}")
        self.model, self.clique_limit = model, clique_limit
        self.laws = LocalLaws(model)
        self.sizes = self.laws.sizes
        n = len(self.sizes)
        if method == "auto":
            method = "exact" if model.num_states <= exact_limit else "projected"
        #: ``"exact"`` or ``"projected"``: what this filter does.
        self.method = method
        if method == "exact":
            self.clusters: tuple[tuple[int, ...], ...] = (tuple(range(n)),)
        elif clusters is None:
            self.clusters = default_clusters(self.laws)
        else:
            self.clusters = self._named_clusters(clusters)
        self._trees: dict[int, JunctionTree | None] = {}
        self._orders: dict[tuple[int, int], list[int] | None] = {}
        self._obs_index = {c.name: j for j, c in enumerate(model.observation_components)}

    def _named_clusters(self, clusters: Sequence[Sequence[str]]) -> tuple[tuple[int, ...], ...]:
        names = [c.name for c in self.model.components]
        out = []
        for cluster in clusters:
            for name in cluster:
                if name not in names:
                    raise UnknownNameError("state component", name, names)
            out.append(tuple(sorted(names.index(name) for name in cluster)))
        flat = sorted(k for c in out for k in c)
        if flat != list(range(len(names))):
            raise VigiaError(f"clusters must name every component exactly once, got {clusters}")
        return tuple(sorted(out))

    def describe(self) -> str:
        """One line for traces: what the belief is and where its limits are."""
        n, S = len(self.sizes), self.model.num_states
        if self.method == "exact":
            return f"factored exact: the joint over {n} components ({S} states) as a tensor"
        widest = max(math.prod(self.sizes[k] for k in c) for c in self.clusters)
        trees = [self._tree(a) for a in range(len(self.model.actions))]
        sequential = [self.model.actions[a] for a, t in enumerate(trees)
                      if t.largest > self.clique_limit]
        text = (f"factored projected (Boyen-Koller): {len(self.clusters)} clusters of at most "
                f"{widest} states over {n} components ({S:.3g} joint states); largest junction-"
                f"tree clique {max(t.largest for t in trees)} entries")
        if sequential:
            text += (f"; under {' '.join(sequential)} over {self.clique_limit}: likelihoods "
                     "conditioned on one at a time")
        return text

    # -- beliefs ---------------------------------------------------------------------------

    def start(self) -> FactoredBelief:
        """The model's start belief in this filter's clusters."""
        model = self.model
        if model.start == "uniform":
            marginals = [np.full(K, 1.0 / K) for K in self.sizes]
        else:
            given = {} if model.start == "nominal" else model.start
            marginals = []
            for comp, K in zip(model.components, self.sizes, strict=True):
                p = given.get(comp.name)  # type: ignore[union-attr]
                if p is None:
                    p = [1.0] + [0.0] * (K - 1)
                elif comp.is_binary and len(p) == 1:
                    p = [1.0 - p[0], p[0]]
                marginals.append(np.asarray(p, dtype=np.float64))
        tables = tuple(_einsum([(marginals[k], [k]) for k in c], list(c)) for c in self.clusters)
        return FactoredBelief(self.clusters, tables)

    def from_joint(self, flat: np.ndarray) -> FactoredBelief:
        """The flat belief ``(S,)`` (the flat model's order) projected onto this filter's
        clusters (for tests and comparisons on small models)."""
        tensor = np.asarray(flat, dtype=np.float64).reshape(self.sizes, order="F")
        n = len(self.sizes)
        return FactoredBelief(self.clusters, tuple(
            tensor.sum(axis=tuple(k for k in range(n) if k not in c)) for c in self.clusters))

    def observation(self, observed: Mapping[str, str] | Iterable[str]) -> tuple[int, ...]:
        """The value index of every observation component, from a mapping of names to values or
        from the names of the fired (binary) components."""
        comps = self.model.observation_components
        values = [0] * len(comps)
        items = observed.items() if isinstance(observed, Mapping) else (
            (name, "true") for name in observed)
        for name, value in items:
            j = self._obs_index.get(name)
            if j is None:
                raise UnknownNameError("observation component", name, self._obs_index)
            values[j] = comps[j].value_index(value)
        return tuple(values)

    def observation_name(self, values: Sequence[int]) -> str:
        """The joint observation's name as the flat model has it (``EPS_LD``, ``none``)."""
        comps = self.model.observation_components
        return "_".join(p for c, v in zip(comps, values, strict=True)
                        if (p := c.label(int(v)))) or "none"

    def _action(self, action: int | str) -> int:
        if isinstance(action, str):
            if action not in self.model.actions:
                raise UnknownNameError("action", action, self.model.actions)
            return self.model.actions.index(action)
        return int(action)

    def observable(self) -> frozenset[str]:
        """The observation components some action observes (the monitors' may report)."""
        return frozenset(c for names in self.model.observable.values() for c in names)

    def observed_by(self, action: int) -> frozenset[str]:
        """The observation components ``action`` can observe (the factored file's list)."""
        return frozenset(self.model.observable.get(self.model.actions[action], ()))

    # -- the update ------------------------------------------------------------------------

    def predict(self, belief: FactoredBelief, action: int | str) -> FactoredBelief:
        """The next state's belief before the observation (projected onto the clusters)."""
        a = self._action(action)
        factors = self.laws.transitions[a]
        where = {k: i for i, c in enumerate(belief.clusters) for k in c}
        tables = []
        for c, cluster in enumerate(belief.clusters):
            parents = {p for k in cluster for p in factors[k].scope}
            if set(cluster) >= parents:
                key = (a, c)
                if key not in self._orders:
                    self._orders[key] = _order(cluster, factors)
                tables.append(forward(belief.tables[c], cluster, factors, self._orders[key]))
                continue
            touched = sorted({where[p] for p in parents})
            ops = [(belief.tables[i], [("old", k) for k in belief.clusters[i]])
                   for i in touched]
            ops += [(factors[k].table, [*(("old", p) for p in factors[k].scope), ("new", k)])
                    for k in cluster]
            tables.append(_einsum(ops, [("new", k) for k in cluster]))
        return FactoredBelief(belief.clusters, tuple(tables))

    def update(self, belief: FactoredBelief, action: int | str,
               observation: Sequence[int] | Mapping[str, str] | Iterable[str]
               ) -> FactoredBelief:
        """The posterior after ``action`` and ``observation`` (values per observation
        component, or as :meth:`observation` takes it); an observation the model gives
        probability 0 raises :class:`~vigia.errors.ImpossibleObservationError`."""
        a = self._action(action)
        m = len(self.model.observation_components)
        if not (isinstance(observation, Sequence) and len(observation) == m and m
                and all(isinstance(v, int | np.integer) for v in observation)):
            observation = self.observation(observation)  # type: ignore[arg-type]
        values = tuple(int(v) for v in observation)  # type: ignore[union-attr]
        likelihoods = self._likelihoods(a, values)
        if belief.exact:
            tensor = self.predict(belief, a).tables[0]
            for scope, table in likelihoods:
                shape = [self.sizes[k] if k in scope else 1 for k in range(tensor.ndim)]
                tensor *= table.reshape(shape)
            total = float(tensor.sum())
            self._check(total, a, values)
            return FactoredBelief(belief.clusters, (tensor / total,))
        tree = self._two_slice(a)
        if tree is not None:  # parents across clusters: condition on x and y together
            n, ones = len(self.sizes), [np.ones([self.sizes[k] for k in c]) for c in self.clusters]
            tables = [*belief.tables, *(f.table for f in self.laws.transitions[a]),
                      *(t for _, t in likelihoods), *ones]
            return self._project(tree, tables, len(tables) - len(ones), n, a, values)
        predicted = self.predict(belief, a)
        tree = self._tree(a)
        if tree.largest > self.clique_limit:
            return self._sequential(predicted, likelihoods, a, values)
        return self._project(tree, [*predicted.tables, *(t for _, t in likelihoods)], 0, 0, a,
                             values)

    def _project(self, tree: JunctionTree, tables: list[np.ndarray], first: int, offset: int,
                 a: int, values: Sequence[int]) -> FactoredBelief:
        """The clusters' marginals of the product of ``tables``: those of the clusters' own
        tables, from ``tables[first]`` on, over the variables ``offset + k``."""
        homes = tree.home[first:first + len(self.clusters)]
        cliques, total = tree.calibrate(tables, sorted(set(homes)))
        self._check(total, a, values)
        out = []
        for cluster, home in zip(self.clusters, homes, strict=True):
            clique = tree.cliques[home]
            drop = tuple(i for i, v in enumerate(clique) if v - offset not in cluster)
            marginal = cliques[home].sum(axis=drop)
            out.append(marginal / marginal.sum())
        return FactoredBelief(self.clusters, tuple(out))

    def update_or_predict(self, belief: FactoredBelief, action: int | str,
                          observation: Sequence[int]) -> tuple[FactoredBelief, str | None]:
        """The posterior and ``None``; or, for an observation of probability 0, the prediction
        and why (the supervisor's step reports it; nothing is raised)."""
        try:
            return self.update(belief, action, observation), None
        except ImpossibleObservationError as error:
            return self.predict(belief, action), str(error).split(": ", 1)[1].split(";")[0]

    def _likelihoods(self, a: int, values: Sequence[int]
                     ) -> list[tuple[tuple[int, ...], np.ndarray]]:
        out = []
        for j, factor in enumerate(self.laws.observations[a]):
            if factor is None:
                if values[j] != 0:
                    self._check(0.0, a, values)
                continue
            out.append((factor.scope, np.asarray(factor.table[..., values[j]], order="C")))
        return out

    def _two_slice(self, a: int) -> JunctionTree | None:
        """Where some component's parents lie in another cluster, the junction tree over the
        current (``k``) and next (``n + k``) values together: projecting the prediction first
        would add an error Boyen and Koller's scheme does not have. ``None`` where every
        cluster holds its components' parents (the prediction is then a product already) or
        the tree would exceed the clique limit (then: predict, project, condition)."""
        key = -1 - a
        if key not in self._trees:
            factors = self.laws.transitions[a]
            where = {k: i for i, c in enumerate(self.clusters) for k in c}
            if all(where[p] == where[k] for k, f in enumerate(factors) for p in f.scope):
                self._trees[key] = None
            else:
                n = len(self.sizes)
                scopes = [*self.clusters, *((*f.scope, n + k) for k, f in enumerate(factors)),
                          *(tuple(n + v for v in f.scope)
                            for f in self.laws.observations[a] if f is not None),
                          *(tuple(n + v for v in c) for c in self.clusters)]
                tree = JunctionTree(self.sizes * 2, scopes)
                self._trees[key] = tree if tree.largest <= self.clique_limit else None
        return self._trees[key]

    def _tree(self, a: int) -> JunctionTree:
        tree = self._trees.get(a)
        if tree is None:
            scopes = [*self.clusters,
                      *(f.scope for f in self.laws.observations[a] if f is not None)]
            tree = self._trees[a] = JunctionTree(self.sizes, scopes)
        return tree

    def _sequential(self, predicted: FactoredBelief,
                    likelihoods: list[tuple[tuple[int, ...], np.ndarray]], a: int,
                    values: Sequence[int]) -> FactoredBelief:
        """Assumed-density filtering: one likelihood at a time, each projected at once."""
        tables = list(predicted.tables)
        where = {k: i for i, c in enumerate(predicted.clusters) for k in c}
        for scope, table in likelihoods:
            touched = sorted({where[k] for k in scope})
            members = [k for i in touched for k in predicted.clusters[i]]
            joint = _einsum([*((tables[i], predicted.clusters[i]) for i in touched),
                             (table, scope)], members)
            total = float(joint.sum())
            self._check(total, a, values)
            for i in touched:
                cluster = predicted.clusters[i]
                drop = tuple(x for x, k in enumerate(members) if k not in cluster)
                tables[i] = joint.sum(axis=drop) / total
        return FactoredBelief(predicted.clusters, tuple(tables))

    def _check(self, total: float, a: int, values: Sequence[int]) -> None:
        if 0.0 < total < np.inf:
            return
        if not np.isfinite(total):
            raise VigiaError(f"{self.model.source}: the belief has non-finite entries")
        raise ImpossibleObservationError(
            f"{self.model.source}: observation {self.observation_name(values)!r} has probability "
            f"0 after action {self.model.actions[a]!r}; the model says it cannot happen: check "
            "the observation source and the model's observation probabilities")

    # -- reading a belief ------------------------------------------------------------------

    def marginals(self, belief: FactoredBelief) -> dict[str, float]:
        """``P(label)`` for every non-nominal value's label (``NNP``, ``battery-low``), in
        declaration order, as :func:`vigia.model.joint.component_marginals` gives them."""
        out: dict[str, float] = {}
        for comp, p in zip(self.model.components, belief.marginals(), strict=True):
            for v in range(1, len(comp.values)):
                out[comp.label(v)] = float(p[v])  # type: ignore[index]
        return out

    def state_name(self, values: Sequence[int]) -> str:
        return "_".join(p for c, v in zip(self.model.components, values, strict=True)
                        if (p := c.label(int(v)))) or NOMINAL

    def top(self, belief: FactoredBelief, count: int) -> tuple[tuple[str, float], ...]:
        """The ``count`` most likely joint states by name, best first."""
        return tuple((self.state_name(v), p) for p, v in belief.best(count))


def default_clusters(laws: LocalLaws) -> tuple[tuple[int, ...], ...]:
    """Components tied by a transition rule (a child and its parents, under any action) share a
    cluster while it stays within :data:`CLUSTER_LIMIT` states (so the prediction stays a
    product), then components an observation's law ties (its parents), within the same limit:
    what one symptom couples is what a projection would lose."""
    n = len(laws.sizes)
    group = list(range(n))

    def root(k: int) -> int:
        while group[k] != k:
            k = group[k]
        return k

    def states(r: int) -> int:
        return math.prod(laws.sizes[k] for k in range(n) if root(k) == r)

    ties = [(k, p) for per_action in laws.transitions
            for k, factor in enumerate(per_action) for p in factor.scope]
    ties += [(f.scope[0], p) for per_action in laws.observations for f in per_action
             if f is not None and f.scope for p in f.scope]
    for k, p in ties:
        a, b = root(k), root(p)
        if a != b and states(a) * states(b) <= CLUSTER_LIMIT:
            group[max(a, b)] = min(a, b)
    clusters: dict[int, list[int]] = {}
    for k in range(n):
        clusters.setdefault(root(k), []).append(k)
    return tuple(tuple(c) for c in sorted(clusters.values()))


def flat_observation(model: FactoredModel, values: Sequence[int]) -> int:
    """The flat model's index of the observation with these values (mixed radix, first least
    significant)."""
    index, stride = 0, 1
    for comp, v in zip(model.observation_components, values, strict=True):
        index += int(v) * stride
        stride *= len(comp.values)
    return index


def observation_values(model: FactoredModel, z: int) -> tuple[int, ...]:
    """The values per observation component of the flat observation index ``z``."""
    out = []
    for comp in model.observation_components:
        out.append(z % len(comp.values))
        z //= len(comp.values)
    return tuple(out)


__all__ = [
    "CLIQUE_LIMIT",
    "EXACT_LIMIT",
    "FactoredBelief",
    "FactoredFilter",
    "JunctionTree",
    "LocalLaws",
    "backward",
    "default_clusters",
    "flat_observation",
    "forward",
    "observation_values",
]
