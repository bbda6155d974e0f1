"""Point-based POMDP solving: heuristic search value iteration (HSVI2) with two bounds.

:func:`solve` brackets the optimal value of the start belief between a lower bound, a set of alpha
vectors (the policy it returns), and an upper bound, a sawtooth over belief points. It is anytime:
stop it at any moment (``time_limit``, in CPU seconds) and both bounds are valid. Why HSVI2 and not
PBVI/Perseus (also here, as ``perseus``): it searches from the start belief only where the gap
between the bounds matters, and the upper bound tells it when to stop;
``benchmarks/bench_solvers.py`` measures both (docs/solvers.md).

The bounds start from a blind policy (lower: one vector per action, the value of repeating that
action forever) and from the fast informed bound (upper, iterated from the COMDP's Q values). A
trial walks down from the start belief, taking the action with the best upper Q and the
observation with the largest weighted excess gap, until the gap is small for its depth; then it
backs up both bounds on the way back (Smith and Simmons 2004, 2005).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from numba import njit
from threadpoolctl import threadpool_limits

from vigia.core.alpha import AlphaVectors
from vigia.errors import ConfigError, ModelError, UnknownNameError
from vigia.model.pomdp import POMDP
from vigia.solvers.mdp import value_iteration


class CpuClock:
    """CPU seconds used by this process, all its threads (:func:`time.process_time`), read
    afresh once ``refresh`` wall seconds have passed: the read is a system call, and on a loaded
    machine it took milliseconds (a profile of a solver run at load 14 put a quarter of the run
    in it). Between reads the clock stands still, so it never runs ahead of the process."""

    def __init__(self, refresh: float = 0.005) -> None:
        self.refresh = refresh
        self._wall = -np.inf
        self._cpu = 0.0

    def __call__(self) -> float:
        wall = time.perf_counter()
        if wall - self._wall >= self.refresh:
            self._wall, self._cpu = wall, time.process_time()
        return self._cpu


#: The solvers' clock: ``time_limit`` counts CPU seconds of this process, as SARSOP's
#: ``--timeout`` does, so that a run on a busy machine does as much work as on a quiet one.
cpu_seconds = CpuClock()
#: How many beliefs Perseus samples by random walks from the start belief.
PERSEUS_BELIEFS = 1000
#: The upper bound's points are pruned when they have grown by this factor since the last time.
PRUNE_GROWTH = 2
#: Below this fraction of non-zero entries, transition matrices are used in CSR form.
SPARSE_DENSITY = 0.05
#: HSVI2's tree of beliefs is dropped (and grown again from the start belief) past this many
#: bytes: it is a cache of successor bounds, the bounds themselves stay.
TREE_BYTES = 256 * 2**20


@dataclass(frozen=True)
class Bounds:
    """The bounds on the start belief's value at one moment of a run, after ``trials`` trials
    (hsvi) or stages (perseus); ``seconds``: CPU seconds since the start."""

    seconds: float
    lower: float
    upper: float
    vectors: int
    points: int
    trials: int

    @property
    def gap(self) -> float:
        return self.upper - self.lower


@dataclass(frozen=True)
class PointBasedResult:
    """A solver run: the bounds at the start belief, the policy, and how the bounds improved.

    ``lower`` is exactly ``alpha.value(model.start)``; ``seconds`` are CPU seconds.
    """

    lower: float
    upper: float
    alpha: AlphaVectors
    seconds: float
    history: tuple[Bounds, ...]
    solver: str
    converged: bool

    @property
    def gap(self) -> float:
        return self.upper - self.lower


Progress = Callable[[Bounds], None]


class Dynamics:
    """The model's arrays in the forms the bounds need: ``R (A,S)``, ``T[a]``, ``O (A,Z,S)``."""

    def __init__(self, model: POMDP) -> None:
        if not 0.0 <= model.discount < 1.0:
            raise ModelError(
                f"{model.source}: discount {model.discount:g} has no bounded infinite-horizon "
                "value, so point-based bounds do not exist; give the model a discount below 1 "
                "(e.g. 'discount: 0.95')")
        self.discount = model.discount
        self.R = np.ascontiguousarray(model.R)
        #: ``O[a, z, s'] = O(z | a, s')``: observation-major, as successors are laid out.
        self.O = np.ascontiguousarray(
            np.stack([model.dense_O(a).T for a in range(model.num_actions)]))
        S = model.num_states
        nnz = sum(m.nnz if sp.issparse(m) else np.count_nonzero(m) for m in model.T)
        self.sparse = nnz < SPARSE_DENSITY * S * S * model.num_actions
        if self.sparse:
            self.T = [sp.csr_array(m) for m in model.T]
            #: ``T(s' | s, a)`` with rows ``(a, s')``: one product predicts every action.
            self.T_stacked = sp.csr_array(sp.vstack([m.T for m in self.T], format="csr"))
        else:
            self.T_dense = np.stack([model.dense_T(a) for a in range(model.num_actions)])
            self.T = list(self.T_dense)

    @property
    def num_actions(self) -> int:
        return self.R.shape[0]

    @property
    def num_observations(self) -> int:
        return self.O.shape[1]

    def successors(self, belief: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The states reachable from ``belief`` in one step ``(K,)``, and the successors there:
        ``J[a, z, k] = P(s'_k, z | belief, a)``, shape ``(A, Z, K)``, unnormalized."""
        if self.sparse:
            predicted = (self.T_stacked @ belief).reshape(self.num_actions, -1)
        else:
            support = np.flatnonzero(belief)
            predicted = np.einsum("s,ast->at", belief[support], self.T_dense[:, support, :])
        reach = np.flatnonzero(predicted.any(axis=0))
        return reach, predicted[:, None, reach] * self.O[:, :, reach]

    def backup_vector(self, a: int, future: np.ndarray) -> np.ndarray:
        """``R_a + gamma T_a future``: the vector of doing ``a``, then the plans in ``future``."""
        return self.R[a] + self.discount * (self.T[a] @ future)


def _grown(array: np.ndarray, size: int) -> np.ndarray:
    """``array`` with room for at least ``size`` rows (doubling), its content kept."""
    if size <= len(array):
        return array
    bigger = np.zeros((max(size, 2 * len(array)), *array.shape[1:]), dtype=array.dtype)
    bigger[:len(array)] = array
    return bigger


class LowerBound:
    """Alpha vectors, grown by backups.

    Every vector gets an id, in the order added, that it keeps: :meth:`values` can look at the
    vectors added since a given id only (a belief whose best value is cached need not scan the
    older ones again). :meth:`compact` drops the vectors that a later one dominates everywhere.
    Nothing else is pruned: every vector's plan then continues with vectors of the set (or better
    ones), so acting greedily by the set earns at least what it promises. The vectors are also
    kept state-major, ``(S, N)``, so that the rows of a belief's support are contiguous (a gather
    of columns cost about twice as much).
    """

    def __init__(self, actions: np.ndarray, vectors: np.ndarray,
                 ids: np.ndarray | None = None) -> None:
        self.size = len(actions)
        ids = np.arange(self.size) if ids is None else ids
        #: The id the next vector gets.
        self.next_id = int(ids[-1]) + 1 if self.size else 0
        self._ids = _grown(np.array(ids, dtype=np.int64), 64)
        self._actions = _grown(np.array(actions, dtype=np.int64), 64)
        self._vectors = _grown(np.array(vectors, dtype=np.float64), 64)
        self._by_state = np.ascontiguousarray(self._vectors.T)
        self._dropped = np.zeros(len(self._actions), dtype=bool)

    def __len__(self) -> int:
        return self.size

    @property
    def actions(self) -> np.ndarray:
        return self._actions[:self.size]

    @property
    def vectors(self) -> np.ndarray:
        return self._vectors[:self.size]

    def values(self, beliefs: np.ndarray, support: np.ndarray | None = None, since: int = 0
               ) -> tuple[np.ndarray, np.ndarray]:
        """Best value ``(K,)`` and the id of the winning vector ``(K,)`` for (unnormalized)
        beliefs ``(K, S)``, or ``(K, len(support))`` with only the columns of the states in
        ``support``; among the vectors of id ``since`` or more only (``-inf`` and id -1 when
        there are none)."""
        if support is None:
            support = np.flatnonzero(beliefs.any(axis=0))
            beliefs = beliefs[:, support]
        first = int(np.searchsorted(self._ids[:self.size], since))
        if first == self.size:
            return np.full(len(beliefs), -np.inf), np.full(len(beliefs), -1, dtype=np.int64)
        scores = beliefs @ self._by_state[support, first:self.size]
        best = np.argmax(scores, axis=1)
        return scores[np.arange(len(best)), best], self._ids[first + best]

    def rows(self, ids: np.ndarray) -> np.ndarray:
        """Where the vectors of ``ids`` are now, -1 for an id no longer in the set."""
        ids = np.asarray(ids)
        if self.size == 0:
            return np.full(ids.shape, -1, dtype=np.int64)
        rows = np.minimum(np.searchsorted(self._ids[:self.size], ids), max(self.size - 1, 0))
        return np.where(self._ids[rows] == ids, rows, -1)

    def add(self, action: int, vector: np.ndarray) -> None:
        self._dropped[:self.size] |= np.all(self.vectors <= vector, axis=1)
        if self.size == len(self._actions):
            self._ids, self._actions, self._vectors, self._dropped = (
                _grown(x, self.size + 1)
                for x in (self._ids, self._actions, self._vectors, self._dropped))
            self._by_state = np.ascontiguousarray(self._vectors.T)
        self._ids[self.size] = self.next_id
        self._actions[self.size], self._vectors[self.size] = action, vector
        self._by_state[:, self.size] = vector
        self._dropped[self.size] = False
        self.size += 1
        self.next_id += 1

    def compact(self) -> None:
        """Remove the dominated vectors; the others keep their ids (their rows change)."""
        keep = np.flatnonzero(~self._dropped[:self.size])
        if len(keep) < self.size:
            next_id = self.next_id
            self.__init__(self.actions[keep], self.vectors[keep],  # type: ignore[misc]
                          self._ids[keep])
            self.next_id = next_id

    def alpha(self) -> AlphaVectors:
        return AlphaVectors(self.actions.copy(), self.vectors.copy())


@njit(cache=True)
def _sawtooth_drop(queries, column, index, value_inv, ptr, coef, order, dead,
                   start):  # pragma: no cover
    """For each query ``q``: ``min(start_q, min_i coef_i * min_{s in supp b_i} q[s] / b_i[s])``.

    ``q[s]`` is ``queries[k, column[s]]``, 0 where ``column[s]`` is -1 (a state outside the
    queries' support). Points come in ``order`` of ascending ``coef`` (the deepest first), so the
    scan stops at the first point that cannot beat the best found; a point's entries come
    largest ``b_i[s]`` first, so its scan soon finds a ratio small enough to stop at. ``dead``
    points are skipped.
    """
    out = np.empty(queries.shape[0])
    for k in range(queries.shape[0]):
        q = queries[k]
        best = start[k]
        for m in order:
            c = coef[m]
            if c >= best:
                break
            if dead[m]:
                continue
            enough = best / c  # a ratio at or below this cannot beat ``best``
            ratio = np.inf
            for j in range(ptr[m], ptr[m + 1]):
                col = column[index[j]]
                x = 0.0 if col < 0 else q[col] * value_inv[j]
                if x < ratio:
                    ratio = x
                    if ratio <= enough:
                        break
            if ratio > enough:
                best = c * ratio
        out[k] = best
    return out


class UpperBound:
    """The sawtooth upper bound: corner values ``(S,)`` and belief points with their values.

    ``U(b) = corner . b + min(0, min_i (v_i - corner . b_i) min_{s: b_i(s) > 0} b(s) / b_i(s))``;
    it is positively homogeneous, so unnormalized beliefs give ``P(z) U(b_z)`` directly. Points
    are kept as CSR rows of ``1 / b_i(s)``, in buffers that grow by doubling; each has an id, in
    the order added, so that :meth:`values` can scan only the points added since a belief's
    cached bound was computed (a point only ever lowers the sawtooth).
    """

    def __init__(self, corner: np.ndarray) -> None:
        self.corner = np.asarray(corner, dtype=np.float64)
        self.size = 0
        self.nnz = 0
        #: The id the next point gets.
        self.next_id = 0
        self._ids = np.zeros(64, dtype=np.int64)
        self._index = np.zeros(1024, dtype=np.int64)
        self._value_inv = np.zeros(1024)
        self._ptr = np.zeros(65, dtype=np.int64)
        self._coef = np.zeros(64)
        self.order = np.zeros(0, dtype=np.int64)

    def __len__(self) -> int:
        return self.size

    def values(self, beliefs: np.ndarray, support: np.ndarray | None = None, since: int = 0,
               bound: np.ndarray | None = None, dead: np.ndarray | None = None) -> np.ndarray:
        """``U`` at each row of ``beliefs (K, S)`` (or ``(K, len(support))`` on the states of
        ``support``), from the points of id ``since`` or more only, and no higher than
        ``bound (K,)`` (a cached upper bound at the same beliefs), leaving out ``dead`` points."""
        if support is None:
            support = np.flatnonzero(beliefs.any(axis=0))
            beliefs = beliefs[:, support]
        beliefs = np.ascontiguousarray(beliefs)
        base = beliefs @ self.corner[support]
        start = np.zeros(len(beliefs)) if bound is None else np.minimum(0.0, bound - base)
        order = self.order
        if since > 0:
            first = int(np.searchsorted(self._ids[:self.size], since))
            order = order[order >= first]
        if dead is None:
            dead = np.zeros(self.size, dtype=np.bool_)
        column = np.full(len(self.corner), -1, dtype=np.int64)
        column[support] = np.arange(len(support))
        drop = _sawtooth_drop(beliefs, column, self._index, self._value_inv, self._ptr,
                              self._coef[:self.size], order, dead, start)
        return base + drop

    def add(self, belief: np.ndarray, value: float) -> None:
        support = np.flatnonzero(belief)
        support = support[np.argsort(-belief[support], kind="stable")]
        end = self.nnz + len(support)
        self._index, self._value_inv = _grown(self._index, end), _grown(self._value_inv, end)
        self._ptr, self._coef = _grown(self._ptr, self.size + 2), _grown(self._coef, self.size + 1)
        self._ids = _grown(self._ids, self.size + 1)
        self._index[self.nnz:end] = support
        # A denormal weight's inverse overflows: a smaller factor only loosens the bound.
        self._value_inv[self.nnz:end] = 1.0 / np.maximum(belief[support], 1e-300)
        coef = value - belief @ self.corner
        self._coef[self.size] = coef
        self._ids[self.size] = self.next_id
        self.order = np.insert(self.order, np.searchsorted(self._coef[self.order], coef),
                               self.size)
        self.size += 1
        self.next_id += 1
        self.nnz = end
        self._ptr[self.size] = end

    def prune(self) -> None:
        """Drop the points that the other points already bound as tightly at their own belief;
        the others keep their ids."""
        dead = np.zeros(self.size, dtype=np.bool_)
        for m in range(self.size):
            lo, hi = self._ptr[m], self._ptr[m + 1]
            support = self._index[lo:hi]
            query = 1.0 / self._value_inv[lo:hi][None]
            dead[m] = True
            dead[m] = (self.values(query, support, dead=dead)[0]
                       <= query[0] @ self.corner[support] + self._coef[m])
        sizes = np.diff(self._ptr[:self.size + 1])
        entries = np.repeat(~dead, sizes)
        self._index = self._index[:self.nnz][entries]
        self._value_inv = self._value_inv[:self.nnz][entries]
        self._ptr = np.concatenate([[0], np.cumsum(sizes[~dead])])
        self._coef = self._coef[:self.size][~dead]
        self._ids = self._ids[:self.size][~dead]
        self.size, self.nnz = len(self._coef), len(self._index)
        self.order = np.argsort(self._coef, kind="stable")


def blind_lower_bound(dyn: Dynamics, seconds: float) -> LowerBound:
    """One vector per action: its value when repeated forever, iterated up from below."""
    A = dyn.num_actions
    gamma = dyn.discount
    vectors = np.repeat((dyn.R.min(axis=1) / (1.0 - gamma))[:, None], dyn.R.shape[1], axis=1)
    deadline = cpu_seconds() + seconds
    for _ in range(10_000):
        new = np.stack([dyn.R[a] + gamma * (dyn.T[a] @ vectors[a]) for a in range(A)])
        change = np.abs(new - vectors).max()
        vectors = new
        if change < 1e-9 or cpu_seconds() > deadline:
            break
    return LowerBound(np.arange(A), vectors)


def informed_upper_bound(dyn: Dynamics, q_mdp: np.ndarray, seconds: float) -> np.ndarray:
    """Corner values from the fast informed bound, iterated down from the COMDP's ``Q (A, S)``.

    ``Q(s,a) = R(a,s) + gamma sum_z max_a' sum_s' T(s,a,s') O(a,s',z) Q(s',a')``; every iterate
    from a bound above its fixed point stays above it, so stopping at any time is safe.
    """
    A, Z = dyn.num_actions, dyn.num_observations
    q = q_mdp.copy()
    deadline = cpu_seconds() + seconds
    for _ in range(10_000):
        new = np.empty_like(q)
        for a in range(A):
            weighted = (dyn.O[a].T[:, :, None] * q.T[:, None, :]).reshape(len(q.T), Z * A)
            ahead = np.asarray(dyn.T[a] @ weighted).reshape(-1, Z, A)
            new[a] = dyn.R[a] + dyn.discount * ahead.max(axis=2).sum(axis=1)
        new = np.minimum(new, q)
        change = np.abs(new - q).max()
        q = new
        if change < 1e-9 or cpu_seconds() > deadline:
            break
    return q.max(axis=0)


@dataclass(eq=False)
class _Node:
    """A belief of the search, with the bounds of its successors as last computed.

    ``low[a, z]``/``high[a, z]`` are ``P(z) L(b_z)`` and ``P(z) U(b_z)`` for the successor
    ``b_z`` of action ``a``, ``best`` the ids of the vectors behind ``low``; they take into
    account the vectors and points of ids below ``low_since`` and ``high_since``: a later look
    scans only the ones added since (each cached bound stays valid). ``children`` are the nodes
    a trial has walked to, kept for the next trials.
    """

    support: np.ndarray
    weights: np.ndarray
    size: int
    prob: np.ndarray
    immediate: np.ndarray
    low: np.ndarray
    high: np.ndarray
    best: np.ndarray
    low_since: int = 0
    high_since: int = 0
    children: dict[tuple[int, int], _Node] = field(default_factory=dict)

    @property
    def belief(self) -> np.ndarray:
        out = np.zeros(self.size)
        out[self.support] = self.weights
        return out


class _Backups:
    """Both bounds of one run, and their backups at a belief."""

    def __init__(self, dyn: Dynamics, lower: LowerBound, upper: UpperBound) -> None:
        self.dyn = dyn
        self.lower = lower
        self.upper = upper
        #: About how many bytes the nodes made so far hold.
        self.node_bytes = 0

    def node(self, belief: np.ndarray) -> _Node:
        """A node at ``belief``, its successors not looked at yet."""
        A, Z = self.dyn.num_actions, self.dyn.num_observations
        support = np.flatnonzero(belief)
        self.node_bytes += 32 * A * Z + 16 * len(support) + 400
        return _Node(support, belief[support], len(belief), np.zeros((A, Z)),
                     self.dyn.R[:, support] @ belief[support], np.full((A, Z), -np.inf),
                     np.full((A, Z), np.inf), np.full((A, Z), -1, dtype=np.int64))

    def expand(self, belief: np.ndarray) -> _Node:
        """A node at ``belief`` with both bounds evaluated at every successor."""
        node = self.node(belief)
        self.look(node)
        return node

    def look(self, node: _Node, successors: tuple[np.ndarray, np.ndarray] | None = None
             ) -> tuple[np.ndarray, np.ndarray]:
        """Bring the node's successor bounds up to date with the vectors and points added since
        its last look; returns its successors ``(reach, joint)`` (:meth:`Dynamics.successors`),
        which can be given again to the next look."""
        reach, joint = successors or self.dyn.successors(node.belief)
        A, Z, K = joint.shape
        flat = joint.reshape(A * Z, K)
        prob = flat.sum(axis=1)
        node.prob = prob.reshape(A, Z)
        live = np.flatnonzero(prob > 0.0)
        low, best, high = node.low.reshape(-1), node.best.reshape(-1), node.high.reshape(-1)
        if self.lower.next_id > node.low_since:
            new, ids = self.lower.values(flat[live], reach, since=node.low_since)
            better = new >= low[live]
            low[live[better]], best[live[better]] = new[better], ids[better]
            lost = live[self.lower.rows(best[live]) < 0]
            if len(lost):  # a cached vector was dominated and dropped: look at all again
                low[lost], best[lost] = self.lower.values(flat[lost], reach)
            node.low_since = self.lower.next_id
        if self.upper.next_id > node.high_since or np.isinf(high[live]).any():
            high[live] = self.upper.values(flat[live], reach, since=node.high_since,
                                           bound=np.minimum(high[live], np.finfo(float).max))
            node.high_since = self.upper.next_id
        return reach, joint

    def child(self, node: _Node, a: int, z: int, reach: np.ndarray,
              joint: np.ndarray) -> _Node:
        """The node's successor ``(a, z)`` (from its ``look``'s ``reach, joint``), made on the
        first walk there and kept."""
        found = node.children.get((a, z))
        if found is None:
            belief = np.zeros(node.size)
            belief[reach] = joint[a, z] / node.prob[a, z]
            found = node.children[a, z] = self.node(belief)
        return found

    def q_values(self, node: _Node) -> tuple[np.ndarray, np.ndarray]:
        """The lower and upper Q values ``(A,)`` at the node."""
        gamma = self.dyn.discount
        low = np.where(node.prob > 0.0, node.low, 0.0)
        high = np.where(node.prob > 0.0, node.high, 0.0)
        return (node.immediate + gamma * low.sum(axis=1),
                node.immediate + gamma * high.sum(axis=1))

    def backup(self, node: _Node) -> tuple[int, np.ndarray]:
        """The lower bound's backed-up vector at the node (with its action); the upper bound
        gets its backed-up value there as a new point where that is tighter."""
        q_low, q_high = self.q_values(node)
        value = float(q_high.max())
        belief = node.belief
        if value < self.upper.values(node.weights[None], node.support)[0] - 1e-12:
            self.upper.add(belief, value)
        a = int(np.argmax(q_low))
        # An observation that cannot follow may continue with any vector of the set.
        rows = np.maximum(self.lower.rows(node.best[a]), 0)
        future = np.einsum("zs,zs->s", self.dyn.O[a], self.lower.vectors[rows])
        return a, self.dyn.backup_vector(a, future)

    def update(self, node: _Node) -> None:
        """Back up both bounds at the node."""
        a, vector = self.backup(node)
        if (vector[node.support] @ node.weights
                > self.lower.values(node.weights[None], node.support)[0][0] + 1e-12):
            self.lower.add(a, vector)


def _hsvi_trial(run: _Backups, root: _Node, epsilon: float, deadline: float) -> None:
    """Walk down from ``root`` while the weighted excess gap is positive; back up on return.

    At depth ``t`` the walk takes the action with the best upper Q and the observation ``z``
    that maximizes ``P(z) (U(b_z) - L(b_z)) - P(z) epsilon / gamma^t``. On the way back each
    node looks again at its successors (only the vectors and points the walk below added) and
    is backed up.
    """
    path: list[tuple[_Node, tuple[np.ndarray, np.ndarray]]] = []
    node = root
    reach, joint = run.look(node)
    threshold = epsilon
    while cpu_seconds() < deadline:
        a = int(np.argmax(run.q_values(node)[1]))
        prob = node.prob[a]
        threshold /= run.dyn.discount
        excess = np.where(prob > 0.0, node.high[a] - node.low[a] - prob * threshold, -np.inf)
        z = int(np.argmax(excess))
        if excess[z] <= 0.0:
            break
        path.append((node, (reach, joint)))
        node = run.child(node, a, z, reach, joint)
        reach, joint = run.look(node)
    run.update(node)
    for parent, successors in reversed(path):
        if cpu_seconds() > deadline:  # a very deep walk (discount near 1) is cut short
            break
        run.look(parent, successors)
        run.update(parent)


def sample_beliefs(dyn: Dynamics, start: np.ndarray, rng: np.random.Generator, count: int,
                   deadline: float) -> np.ndarray:
    """Up to ``count`` distinct beliefs reached by random walks from ``start`` (Perseus)."""
    walk = max(10, round(1.0 / (1.0 - dyn.discount)))
    found = {np.round(start, 12).tobytes(): start}
    belief = start
    for steps in range(1, 50 * count):
        if len(found) >= count or cpu_seconds() > deadline:
            break
        reach, joint = dyn.successors(belief)
        joint = joint[rng.integers(dyn.num_actions)]
        prob = joint.sum(axis=1)
        z = rng.choice(len(prob), p=prob / prob.sum())
        belief = np.zeros_like(start)
        belief[reach] = joint[z] / prob[z]
        found.setdefault(np.round(belief, 12).tobytes(), belief)
        if steps % walk == 0:
            belief = start
    return np.array(list(found.values()))


def _perseus_stage(run: _Backups, beliefs: np.ndarray, rng: np.random.Generator,
                   deadline: float) -> None:
    """One Perseus stage: backups at random beliefs of the set until none is worse off.

    The stage's vectors replace the old ones when it completes (Spaan and Vlassis 2005); a stage
    cut short by the deadline keeps both. Each backup also backs up the upper bound there.
    """
    old = run.lower
    target, best_old = old.values(beliefs)
    best_old = old.rows(best_old)
    target -= 1e-9 * (1.0 + np.abs(target))  # the same dot products, summed in another order
    new = LowerBound(np.zeros(0, dtype=np.int64), np.zeros((0, beliefs.shape[1])))
    reached = np.full(len(beliefs), -np.inf)
    while cpu_seconds() < deadline:
        waiting = np.flatnonzero(reached < target)
        if waiting.size == 0:
            run.lower = new
            break
        i = int(rng.choice(waiting))
        action, vector = run.backup(run.expand(beliefs[i]))
        if vector @ beliefs[i] < target[i]:
            action, vector = int(old.actions[best_old[i]]), old.vectors[best_old[i]]
        new.add(action, vector)
        reached = np.maximum(reached, beliefs @ vector)
    else:
        run.lower = LowerBound(np.concatenate([old.actions, new.actions]),
                               np.vstack([old.vectors, new.vectors]))
    run.backup(run.expand(beliefs[0]))


class _HsviRun:
    """HSVI2's state between trials: the tree of beliefs walked to, from the start belief."""

    def __init__(self) -> None:
        self.root: _Node | None = None
        self.dropped = 0

    def __call__(self, run: _Backups, start: np.ndarray, rng: np.random.Generator,
                 deadline: float, gap: float) -> None:
        if run.node_bytes > TREE_BYTES:
            self.root, run.node_bytes, self.dropped = None, 0, self.dropped + 1
        if self.root is None:
            self.root = run.node(start)
        _hsvi_trial(run, self.root, 0.5 * gap, deadline)


class _PerseusRun:
    """Perseus's state between stages: the belief set, sampled once at the first stage."""

    def __init__(self) -> None:
        self.beliefs: np.ndarray | None = None

    def __call__(self, run: _Backups, start: np.ndarray, rng: np.random.Generator,
                 deadline: float, gap: float) -> None:
        if self.beliefs is None:
            budget = cpu_seconds() + 0.1 * (deadline - cpu_seconds())
            self.beliefs = sample_beliefs(run.dyn, start, rng, PERSEUS_BELIEFS, budget)
        _perseus_stage(run, self.beliefs, rng, deadline)


#: The solvers by name; each makes one step of progress (a trial, a stage) per call.
SOLVERS: dict[str, Callable[[], Callable[..., None]]] = {
    "hsvi": _HsviRun,
    "perseus": _PerseusRun,
}


def solve(
    model: POMDP,
    *,
    solver: str = "hsvi",
    time_limit: float = 60.0,
    precision: float = 1e-3,
    rng: np.random.Generator | None = None,
    progress: Progress | None = None,
) -> PointBasedResult:
    """Bound the value of ``model.start`` and return the lower bound's alpha-vector policy.

    Stops when ``upper - lower <= precision`` or after ``time_limit`` CPU seconds of this
    process (:data:`cpu_seconds`, as SARSOP's ``--timeout``; the bounds are valid at any stop).
    ``progress`` is called with the bounds after each trial (hsvi) or stage (perseus). ``rng``
    draws Perseus's beliefs (seed 0 where none is given); hsvi is deterministic.
    """
    if solver not in SOLVERS:
        raise UnknownNameError("solver", solver, SOLVERS)
    if not time_limit > 0 or not precision > 0:
        raise ConfigError(f"time_limit and precision must be positive, got {time_limit!r} "
                          f"and {precision!r}")
    rng = np.random.default_rng(0) if rng is None else rng
    # Backups are many small matrix products: BLAS threads only cost time there.
    with threadpool_limits(limits=1, user_api="blas"):
        return _solve(model, solver, time_limit, precision, rng, progress)


def _solve(model: POMDP, solver: str, time_limit: float, precision: float,
           rng: np.random.Generator, progress: Progress | None) -> PointBasedResult:
    step = SOLVERS[solver]()
    started = cpu_seconds()
    deadline = started + time_limit
    dyn = Dynamics(model)
    mdp = value_iteration(model, epsilon=min(precision, 1e-6))
    run = _Backups(dyn, blind_lower_bound(dyn, 0.05 * time_limit),
                   UpperBound(informed_upper_bound(dyn, mdp.Q + mdp.error_bound,
                                                   0.1 * time_limit)))
    start = np.asarray(model.start, dtype=np.float64)
    history: list[Bounds] = []

    def bounds() -> Bounds:
        # Pruning may loosen the sawtooth a little; every value it gave was a valid bound.
        upper = float(run.upper.values(start[None])[0])
        if history:
            upper = min(upper, history[-1].upper)
        return Bounds(cpu_seconds() - started, float(np.max(run.lower.vectors @ start)),
                      upper, len(run.lower), len(run.upper), len(history))

    now = bounds()
    history.append(now)
    prune_upper = 64
    while now.gap > precision and cpu_seconds() < deadline:
        step(run, start, rng, deadline, now.gap)
        if len(run.upper) > prune_upper:
            run.upper.prune()
            prune_upper = PRUNE_GROWTH * max(len(run.upper), 32)
        run.lower.compact()
        now = bounds()
        history.append(now)
        if progress is not None:
            progress(now)
    alpha = run.lower.alpha()
    return PointBasedResult(
        lower=alpha.value(start), upper=now.upper, alpha=alpha,
        seconds=cpu_seconds() - started, history=tuple(history),
        solver=solver,
        converged=now.gap <= precision,
    )
