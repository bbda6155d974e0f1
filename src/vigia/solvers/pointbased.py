"""Point-based POMDP solving: heuristic search value iteration (HSVI2) with two bounds.

:func:`solve` brackets the optimal value of the start belief between a lower bound, a set of alpha
vectors (the policy it returns), and an upper bound, a sawtooth over belief points. It is anytime:
stop it at any moment (``time_limit``) and both bounds are valid. Why HSVI2 and not PBVI/Perseus:
it searches from the start belief only where the gap between the bounds matters, and the upper
bound tells it when to stop; ``benchmarks/bench_solvers.py`` measures both (docs/solvers.md).

The bounds start from a blind policy (lower: one vector per action, the value of repeating that
action forever) and from the fast informed bound (upper, iterated from the COMDP's Q values). A
trial walks down from the start belief, taking the action with the best upper Q and the
observation with the largest weighted excess gap, until the gap is small for its depth; then it
backs up both bounds on the way back (Smith and Simmons 2004, 2005).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numba import njit

from vigia.decision.alpha import AlphaVectors
from vigia.errors import ConfigError, ModelError, UnknownNameError
from vigia.model.pomdp import POMDP

#: How many beliefs Perseus samples by random walks from the start belief.
PERSEUS_BELIEFS = 1000
#: Below this fraction of non-zero entries, transition matrices are used in CSR form.
SPARSE_DENSITY = 0.05


@dataclass(frozen=True)
class Bounds:
    """The bounds on the start belief's value at one moment of a run."""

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

    ``lower`` is exactly ``alpha.value(model.start)``.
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
    """The model's arrays in the forms the bounds need: ``R (A,S)``, ``T[a]``, ``O (A,S,Z)``."""

    def __init__(self, model: POMDP) -> None:
        if not 0.0 <= model.discount < 1.0:
            raise ModelError(
                f"{model.source}: discount {model.discount:g} has no bounded infinite-horizon "
                "value, so point-based bounds do not exist; give the model a discount below 1 "
                "(e.g. 'discount: 0.95')")
        self.model = model
        self.discount = model.discount
        self.R = np.ascontiguousarray(model.R)
        self.O = np.stack([model.dense_O(a) for a in range(model.num_actions)])
        S = model.num_states
        nnz = sum(m.nnz if sp.issparse(m) else np.count_nonzero(m) for m in model.T)
        self.sparse = nnz < SPARSE_DENSITY * S * S * model.num_actions
        if self.sparse:
            self.T = [sp.csr_array(m) for m in model.T]
            self.T_transposed = [sp.csr_array(m.T) for m in self.T]
        else:
            self.T_dense = np.stack([model.dense_T(a) for a in range(model.num_actions)])
            self.T = list(self.T_dense)

    @property
    def num_actions(self) -> int:
        return self.R.shape[0]

    @property
    def num_observations(self) -> int:
        return self.O.shape[2]

    def joint(self, belief: np.ndarray) -> np.ndarray:
        """``J[a, z, s'] = P(s', z | belief, a)``, shape ``(A, Z, S)``: unnormalized successors."""
        if self.sparse:
            predicted = np.stack([t @ belief for t in self.T_transposed])
        else:
            support = np.flatnonzero(belief)
            predicted = np.einsum("s,ast->at", belief[support], self.T_dense[:, support, :])
        return np.ascontiguousarray((predicted[:, :, None] * self.O).transpose(0, 2, 1))

    def backup_vector(self, a: int, chosen: np.ndarray) -> np.ndarray:
        """``R_a + gamma T_a sum_z O_a[:, z] * chosen[z]``: do ``a``, then follow ``chosen[z]``."""
        future = np.einsum("sz,zs->s", self.O[a], chosen)
        return self.R[a] + self.discount * (self.T[a] @ future)


class LowerBound:
    """Alpha vectors, grown by backups; a vector dominated everywhere by a new one is dropped."""

    def __init__(self, actions: np.ndarray, vectors: np.ndarray) -> None:
        self.actions = np.array(actions, dtype=np.int64)
        self.vectors = np.array(vectors, dtype=np.float64)

    def __len__(self) -> int:
        return len(self.actions)

    def values(self, beliefs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Best value ``(K,)`` and winning vector ``(K,)`` for (unnormalized) beliefs ``(K, S)``."""
        support = np.flatnonzero(beliefs.any(axis=0))
        scores = self.vectors[:, support] @ beliefs[:, support].T
        best = np.argmax(scores, axis=0)
        return scores[best, np.arange(scores.shape[1])], best

    def add(self, action: int, vector: np.ndarray) -> None:
        keep = ~np.all(self.vectors <= vector, axis=1)
        self.actions = np.append(self.actions[keep], action)
        self.vectors = np.vstack([self.vectors[keep], vector])

    def alpha(self) -> AlphaVectors:
        return AlphaVectors(self.actions.copy(), self.vectors.copy())


@njit(cache=True)
def _sawtooth_drop(queries, index, value_inv, ptr, coef, skip):  # pragma: no cover - compiled
    """For each query ``q``: ``min(0, min_i coef_i * min_{s in supp b_i} q[s] / b_i[s])``."""
    out = np.zeros(queries.shape[0])
    for k in range(queries.shape[0]):
        best = 0.0
        for m in range(coef.shape[0]):
            c = coef[m]
            if c >= best or m == skip:
                continue
            ratio = np.inf
            for j in range(ptr[m], ptr[m + 1]):
                x = queries[k, index[j]] * value_inv[j]
                if x < ratio:
                    ratio = x
                    if c * ratio >= best:
                        break
            if c * ratio < best:
                best = c * ratio
        out[k] = best
    return out


class UpperBound:
    """The sawtooth upper bound: corner values ``(S,)`` and belief points with their values.

    ``U(b) = corner . b + min(0, min_i (v_i - corner . b_i) min_{s: b_i(s) > 0} b(s) / b_i(s))``;
    it is positively homogeneous, so unnormalized beliefs give ``P(z) U(b_z)`` directly.
    """

    def __init__(self, corner: np.ndarray) -> None:
        self.corner = np.asarray(corner, dtype=np.float64)
        self.index = np.zeros(0, dtype=np.int64)
        self.value_inv = np.zeros(0)
        self.ptr = np.zeros(1, dtype=np.int64)
        self.coef = np.zeros(0)

    def __len__(self) -> int:
        return len(self.coef)

    def values(self, beliefs: np.ndarray, skip: int = -1) -> np.ndarray:
        drop = _sawtooth_drop(beliefs, self.index, self.value_inv, self.ptr, self.coef, skip)
        return beliefs @ self.corner + drop

    def add(self, belief: np.ndarray, value: float) -> None:
        support = np.flatnonzero(belief)
        self.index = np.concatenate([self.index, support])
        self.value_inv = np.concatenate([self.value_inv, 1.0 / belief[support]])
        self.ptr = np.append(self.ptr, self.ptr[-1] + len(support))
        self.coef = np.append(self.coef, value - belief @ self.corner)

    def prune(self) -> None:
        """Drop the points that the other points already bound as tightly at their own belief."""
        keep = np.ones(len(self), dtype=bool)
        for m in range(len(self)):
            lo, hi = self.ptr[m], self.ptr[m + 1]
            belief = np.zeros((1, len(self.corner)))
            belief[0, self.index[lo:hi]] = 1.0 / self.value_inv[lo:hi]
            own = belief[0] @ self.corner + self.coef[m]
            if self.values(belief, skip=m)[0] <= own:
                keep[m] = False
                self.coef[m] = 0.0  # an inert point until it is removed below
        sizes = np.diff(self.ptr)[keep]
        entries = np.repeat(keep, np.diff(self.ptr))
        self.index, self.value_inv = self.index[entries], self.value_inv[entries]
        self.ptr = np.concatenate([[0], np.cumsum(sizes)])
        self.coef = self.coef[keep]


def blind_lower_bound(dyn: Dynamics, seconds: float) -> LowerBound:
    """One vector per action: its value when repeated forever, iterated up from below."""
    A = dyn.num_actions
    gamma = dyn.discount
    vectors = np.repeat((dyn.R.min(axis=1) / (1.0 - gamma))[:, None], dyn.R.shape[1], axis=1)
    deadline = time.perf_counter() + seconds
    for _ in range(10_000):
        new = np.stack([dyn.R[a] + gamma * (dyn.T[a] @ vectors[a]) for a in range(A)])
        change = np.abs(new - vectors).max()
        vectors = new
        if change < 1e-9 or time.perf_counter() > deadline:
            break
    return LowerBound(np.arange(A), vectors)


def informed_upper_bound(dyn: Dynamics, q_mdp: np.ndarray, seconds: float) -> np.ndarray:
    """Corner values from the fast informed bound, iterated down from the COMDP's ``Q (A, S)``.

    ``Q(s,a) = R(a,s) + gamma sum_z max_a' sum_s' T(s,a,s') O(a,s',z) Q(s',a')``; every iterate
    from a bound above its fixed point stays above it, so stopping at any time is safe.
    """
    A, Z = dyn.num_actions, dyn.num_observations
    q = q_mdp.copy()
    deadline = time.perf_counter() + seconds
    for _ in range(10_000):
        new = np.empty_like(q)
        for a in range(A):
            weighted = (dyn.O[a][:, :, None] * q.T[:, None, :]).reshape(len(q.T), Z * A)
            ahead = np.asarray(dyn.T[a] @ weighted).reshape(-1, Z, A)
            new[a] = dyn.R[a] + dyn.discount * ahead.max(axis=2).sum(axis=1)
        new = np.minimum(new, q)
        change = np.abs(new - q).max()
        q = new
        if change < 1e-9 or time.perf_counter() > deadline:
            break
    return q.max(axis=0)


class _Backups:
    """Both bounds of one run, and their backups at a belief."""

    def __init__(self, dyn: Dynamics, lower: LowerBound, upper: UpperBound) -> None:
        self.dyn = dyn
        self.lower = lower
        self.upper = upper

    def q_values(self, belief: np.ndarray) -> tuple[np.ndarray, ...]:
        """The joint successors ``(A, Z, S)``, the lower and upper Q ``(A,)``, the lower and
        upper values ``(A, Z)`` of the (unnormalized) successors and their best vectors."""
        joint = self.dyn.joint(belief)
        A, Z, S = joint.shape
        flat = joint.reshape(A * Z, S)
        low, chosen = self.lower.values(flat)
        high = self.upper.values(flat)
        immediate = self.dyn.R @ belief
        gamma = self.dyn.discount
        low, high = low.reshape(A, Z), high.reshape(A, Z)
        return (joint, immediate + gamma * low.sum(axis=1), immediate + gamma * high.sum(axis=1),
                low, high, chosen.reshape(A, Z))

    def backup(self, belief: np.ndarray) -> tuple[int, np.ndarray]:
        """The lower bound's backed-up vector at ``belief`` (with its action); the upper bound
        gets its backed-up value at ``belief`` as a new point where that is tighter."""
        _, q_low, q_high, _, _, chosen = self.q_values(belief)
        value = float(q_high.max())
        if value < self.upper.values(belief[None])[0] - 1e-12:
            self.upper.add(belief, value)
        a = int(np.argmax(q_low))
        return a, self.dyn.backup_vector(a, self.lower.vectors[chosen[a]])

    def update(self, belief: np.ndarray) -> None:
        """Back up both bounds at ``belief``."""
        a, vector = self.backup(belief)
        if vector @ belief > self.lower.values(belief[None])[0][0] + 1e-12:
            self.lower.add(a, vector)


def _hsvi_trial(run: _Backups, start: np.ndarray, epsilon: float, deadline: float) -> None:
    """Walk down from ``start`` while the weighted excess gap is positive; back up on return.

    At depth ``t`` the walk takes the action with the best upper Q and the observation ``z``
    that maximizes ``P(z) (U(b_z) - L(b_z)) - P(z) epsilon / gamma^t``.
    """
    path = [start]
    belief = start
    threshold = epsilon
    while time.perf_counter() < deadline:
        joint, _, q_high, low, high, _ = run.q_values(belief)
        a = int(np.argmax(q_high))
        prob = joint[a].sum(axis=1)
        threshold /= run.dyn.discount
        excess = high[a] - low[a] - prob * threshold
        z = int(np.argmax(excess))
        if excess[z] <= 0.0:
            break
        belief = joint[a, z] / prob[z]
        path.append(belief)
    for b in reversed(path):
        run.update(b)


def sample_beliefs(dyn: Dynamics, start: np.ndarray, rng: np.random.Generator, count: int,
                   deadline: float) -> np.ndarray:
    """Up to ``count`` distinct beliefs reached by random walks from ``start`` (Perseus)."""
    walk = max(10, round(1.0 / (1.0 - dyn.discount)))
    found = {np.round(start, 12).tobytes(): start}
    belief = start
    for steps in range(1, 50 * count):
        if len(found) >= count or time.perf_counter() > deadline:
            break
        joint = dyn.joint(belief)[rng.integers(dyn.num_actions)]
        prob = joint.sum(axis=1)
        z = rng.choice(len(prob), p=prob / prob.sum())
        belief = joint[z] / prob[z]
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
    target -= 1e-9 * (1.0 + np.abs(target))  # the same dot products, summed in another order
    new = LowerBound(np.zeros(0, dtype=np.int64), np.zeros((0, beliefs.shape[1])))
    reached = np.full(len(beliefs), -np.inf)
    while time.perf_counter() < deadline:
        waiting = np.flatnonzero(reached < target)
        if waiting.size == 0:
            run.lower = new
            break
        i = int(rng.choice(waiting))
        action, vector = run.backup(beliefs[i])
        if vector @ beliefs[i] < target[i]:
            action, vector = int(old.actions[best_old[i]]), old.vectors[best_old[i]]
        new.add(action, vector)
        reached = np.maximum(reached, beliefs @ vector)
    else:
        run.lower = LowerBound(np.concatenate([old.actions, new.actions]),
                               np.vstack([old.vectors, new.vectors]))
    run.backup(beliefs[0])


def _run_hsvi(run: _Backups, start: np.ndarray, rng: np.random.Generator,
              deadline: float, gap: float) -> None:
    _hsvi_trial(run, start, 0.5 * gap, deadline)


class _PerseusRun:
    """Perseus's state between stages: the belief set, sampled once at the first stage."""

    def __init__(self) -> None:
        self.beliefs: np.ndarray | None = None

    def __call__(self, run: _Backups, start: np.ndarray, rng: np.random.Generator,
                 deadline: float, gap: float) -> None:
        if self.beliefs is None:
            budget = time.perf_counter() + 0.1 * (deadline - time.perf_counter())
            self.beliefs = sample_beliefs(run.dyn, start, rng, PERSEUS_BELIEFS, budget)
        _perseus_stage(run, self.beliefs, rng, deadline)


#: The solvers by name; each makes one step of progress (a trial, a stage) per call.
SOLVERS: dict[str, Callable[[], Callable[..., None]]] = {
    "hsvi": lambda: _run_hsvi,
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

    Stops when ``upper - lower <= precision`` or after ``time_limit`` seconds (the bounds are
    valid at any stop). ``progress`` is called with the bounds after each trial (hsvi) or
    stage (perseus). ``rng`` draws Perseus's beliefs; hsvi is deterministic.
    """
    from vigia.solvers.mdp import value_iteration

    if solver not in SOLVERS:
        raise UnknownNameError("solver", solver, SOLVERS)
    if not time_limit > 0 or not precision > 0:
        raise ConfigError(f"time_limit and precision must be positive, got {time_limit!r} "
                          f"and {precision!r}")
    rng = np.random.default_rng() if rng is None else rng
    started = time.perf_counter()
    deadline = started + time_limit
    dyn = Dynamics(model)
    mdp = value_iteration(model, epsilon=min(precision, 1e-6))
    run = _Backups(dyn, blind_lower_bound(dyn, 0.05 * time_limit),
                   UpperBound(informed_upper_bound(dyn, mdp.Q + mdp.error_bound,
                                                   0.1 * time_limit)))
    step = SOLVERS[solver]()
    start = np.asarray(model.start, dtype=np.float64)
    history: list[Bounds] = []

    def bounds() -> Bounds:
        return Bounds(time.perf_counter() - started, float(np.max(run.lower.vectors @ start)),
                      float(run.upper.values(start[None])[0]), len(run.lower),
                      len(run.upper), len(history))

    now = bounds()
    history.append(now)
    next_prune = 64
    while now.gap > precision and time.perf_counter() < deadline:
        step(run, start, rng, deadline, now.gap)
        if len(run.upper) > next_prune:
            run.upper.prune()
            next_prune = 2 * max(len(run.upper), 32)
        now = bounds()
        history.append(now)
        if progress is not None:
            progress(now)
    alpha = run.lower.alpha()
    return PointBasedResult(
        lower=alpha.value(start), upper=now.upper, alpha=alpha,
        seconds=time.perf_counter() - started, history=tuple(history), solver=solver,
        converged=now.gap <= precision,
    )
