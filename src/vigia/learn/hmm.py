"""Exact forward-backward over the action-conditioned HMM of a compiled model, many runs at once.

The hidden chain is the model's joint state; step ``t`` of a run does action ``a_t`` from
``s_{t-1}`` to ``s_t`` and observes ``z_t`` of ``s_t`` (``-1``: not observed). A label of a step
(the components truly active, where the run knows them) multiplies in a 0/1 mask over ``s_t``.
:func:`forward_backward` is the compiled kernel EM runs; :func:`forward_backward_reference` the
same sums written in plain numpy (a loop over steps with BLAS products), the speed baseline and
the test oracle. Both return the log-likelihood per run and the expected counts summed over the
data: ``xi[a, s, s']`` (transitions under ``a``) and ``gz[a, s', z]`` (next state and observation).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from vigia.model.factored import FactoredModel


@dataclass(frozen=True)
class Expectations:
    """What one E-step gives: per-run log-likelihoods, the expected counts, and the first step
    of each run with probability 0 (``-1`` where none)."""

    loglik: np.ndarray  # (R,)
    xi: np.ndarray  # (A, S, S)
    gz: np.ndarray  # (A, S, Z)
    impossible: np.ndarray  # (R,) global step index or -1


_FAST = {"reassoc", "contract", "nsz"}  # lets the sums vectorize; no finite-math assumption
#: Steps per chunk of the kernel's work arrays (three ``(chunk, S)`` arrays).
CHUNK = 1 << 14


@dataclass(frozen=True)
class Factors:
    """``T[a]`` as a product of per-component replacements (what makes the kernel fast).

    Under action ``a`` the steps ``first[a]:first[a+1]`` each replace one component's value
    (digit ``stride``, ``size`` values) by its next value, weighted by ``table[q][s, v']`` =
    ``P(next value v' | s)``. Components that persist are skipped; a component is replaced
    before the components its law depends on, so each weight reads old values only. An action
    whose dependencies form a cycle has ``dense[a]`` and runs as a plain matrix product.
    """

    first: np.ndarray  # (A + 1,)
    stride: np.ndarray  # (Q,)
    size: np.ndarray  # (Q,)
    table: np.ndarray  # (Q, S, Kmax)
    dense: np.ndarray  # (A,) bool


def factor_steps(model: FactoredModel) -> Factors:
    """The :class:`Factors` of ``model``'s transitions."""
    sizes = [len(c.values) for c in model.components]
    S, n, kmax = model.num_states, len(sizes), max(sizes)
    strides = np.cumprod([1, *sizes[:-1]])
    first, stride, size, tables, dense = [0], [], [], [], []
    for action in model.actions:
        laws, parents = {}, {}
        for k in range(n):
            P = model.component_transitions(action, k)
            if np.all(P[np.arange(S), model.state_values[:, k]] == 1.0):
                continue  # persists
            grid = P.reshape(*sizes[::-1], sizes[k])  # axis n-1-j is component j
            laws[k] = P
            parents[k] = {j for j in range(n) if j != k and np.ptp(grid, axis=n - 1 - j).any()}
        order = _children_first(parents)
        dense.append(order is None)
        for k in order or ():
            stride.append(int(strides[k]))
            size.append(sizes[k])
            table = np.zeros((S, kmax))
            table[:, :sizes[k]] = laws[k]
            tables.append(table)
        first.append(len(stride))
    return Factors(np.array(first, dtype=np.int64), np.array(stride, dtype=np.int64),
                   np.array(size, dtype=np.int64),
                   np.array(tables).reshape(len(tables), S, kmax), np.array(dense))


def _children_first(parents: dict[int, set[int]]) -> list[int] | None:
    """An order of the components in which each comes before its parents; None on a cycle."""
    order: list[int] = []
    left = dict(parents)
    while left:
        ready = [k for k in left if not any(k in left[c] for c in left if c != k)]
        if not ready:
            return None
        order.extend(sorted(ready))
        for k in ready:
            del left[k]
    return order


@numba.njit(cache=True, fastmath=_FAST)
def _emission(OT, a, z, lab, masks, out):  # pragma: no cover - compiled
    """``out[s'] = O[a, s', z] * mask(s')``; ``OT`` is ``O`` as ``(A, Z, S)``."""
    for j in range(out.size):
        e = 1.0 if z < 0 else OT[a, z, j]
        out[j] = e * masks[lab, j] if lab >= 0 else e


@numba.njit(cache=True, fastmath=_FAST)
def _predict(T, a, F_first, F_stride, F_size, F_table, F_dense, x, out, tmp
             ):  # pragma: no cover - compiled
    """``out = x @ T[a]``, through the factors where the action has them."""
    S = x.size
    if F_dense[a]:
        out[:] = 0.0
        for i in range(S):
            w = x[i]
            for j in range(S):
                out[j] += w * T[a, i, j]
        return
    out[:] = x
    for q in range(F_first[a], F_first[a + 1]):
        d, K = F_stride[q], F_size[q]
        for high in range(0, S, K * d):
            for base in range(high, high + d):
                if K == 2:  # binary: unrolled
                    i0, i1 = base, base + d
                    f0, f1 = out[i0], out[i1]
                    out[i0] = f0 * F_table[q, i0, 0] + f1 * F_table[q, i1, 0]
                    out[i1] = f0 * F_table[q, i0, 1] + f1 * F_table[q, i1, 1]
                    continue
                for v2 in range(K):
                    acc = 0.0
                    for v in range(K):
                        acc += out[base + v * d] * F_table[q, base + v * d, v2]
                    tmp[v2] = acc
                for v2 in range(K):
                    out[base + v2 * d] = tmp[v2]


@numba.njit(cache=True, fastmath=_FAST)
def _pull(T, a, F_first, F_stride, F_size, F_table, F_dense, w, out, tmp
          ):  # pragma: no cover - compiled
    """``out = T[a] @ w``: the factors in reverse order."""
    S = w.size
    if F_dense[a]:
        for i in range(S):
            acc = 0.0
            for j in range(S):
                acc += T[a, i, j] * w[j]
            out[i] = acc
        return
    out[:] = w
    for q in range(F_first[a + 1] - 1, F_first[a] - 1, -1):
        d, K = F_stride[q], F_size[q]
        for high in range(0, S, K * d):
            for base in range(high, high + d):
                if K == 2:
                    i0, i1 = base, base + d
                    g0, g1 = out[i0], out[i1]
                    out[i0] = F_table[q, i0, 0] * g0 + F_table[q, i0, 1] * g1
                    out[i1] = F_table[q, i1, 0] * g0 + F_table[q, i1, 1] * g1
                    continue
                for v in range(K):
                    acc = 0.0
                    for v2 in range(K):
                        acc += F_table[q, base + v * d, v2] * out[base + v2 * d]
                    tmp[v] = acc
                for v in range(K):
                    out[base + v * d] = tmp[v]


@numba.njit(cache=True, fastmath=_FAST)
def _passes(T, F_first, F_stride, F_size, F_table, F_dense, OT, actions, observations, offsets,
            starts, label_of, masks, prev, weighted, gamma, scale, loglik,
            impossible):  # pragma: no cover - compiled
    """Forward and backward over the runs of one chunk: ``prev[t]`` the filtered belief
    before step ``t``, ``gamma[t]`` the smoothed one after it, ``weighted[t]`` the backward
    message times the emission over the scale (what the expected transitions need)."""
    S = T.shape[1]
    cur = np.empty(S)
    nxt = np.empty(S)
    emit = np.empty(S)
    beta = np.empty(S)
    tmp = np.empty(max(F_table.shape[2], 1))
    for r in range(offsets.size - 1):
        lo, hi = offsets[r], offsets[r + 1]
        cur[:] = starts[r]
        total = 0.0
        bad = -1
        for t in range(lo, hi):
            a = actions[t]
            prev[t] = cur
            _emission(OT, a, observations[t], label_of[t], masks, emit)
            _predict(T, a, F_first, F_stride, F_size, F_table, F_dense, cur, nxt, tmp)
            c = 0.0
            for j in range(S):
                nxt[j] *= emit[j]
                c += nxt[j]
            if not (c > 0.0 and c < np.inf):
                bad = t
                break
            for j in range(S):
                cur[j] = nxt[j] / c
            gamma[t] = cur
            scale[t] = c
            total += np.log(c)
        if bad >= 0:
            impossible[r] = bad
            loglik[r] = -np.inf
            continue
        loglik[r] = total
        beta[:] = 1.0
        for t in range(hi - 1, lo - 1, -1):
            a = actions[t]
            _emission(OT, a, observations[t], label_of[t], masks, emit)
            for j in range(S):
                gamma[t, j] *= beta[j]
                emit[j] *= beta[j] / scale[t]
            weighted[t] = emit
            _pull(T, a, F_first, F_stride, F_size, F_table, F_dense, emit, beta, tmp)


def _accumulate(T: np.ndarray, actions: np.ndarray, observations: np.ndarray, prev: np.ndarray,
                weighted: np.ndarray, gamma: np.ndarray, xi: np.ndarray, gz: np.ndarray) -> None:
    """Add the expected counts of some steps: per action one matrix product for ``xi``, and
    sums of the smoothed beliefs grouped by observation for ``gz``."""
    order = np.lexsort((observations, actions))
    acts, obs = actions[order], observations[order]
    bounds = np.flatnonzero(np.diff(acts)) + 1
    for part in np.split(np.arange(order.size), bounds):
        if part.size == 0:
            continue
        a, rows = acts[part[0]], order[part]
        xi[a] += T[a] * (prev[rows].T @ weighted[rows])
        seen = obs[part] >= 0
        if seen.any():
            z, starts = np.unique(obs[part][seen], return_index=True)
            gz[a][:, z] += np.add.reduceat(gamma[rows[seen]], starts, axis=0).T


def forward_backward(T: np.ndarray, O: np.ndarray, actions: np.ndarray,
                     observations: np.ndarray, offsets: np.ndarray, starts: np.ndarray,
                     label_of: np.ndarray, masks: np.ndarray,
                     factors: Factors | None = None) -> Expectations:
    """The E-step over all runs, compiled (numba): ``T`` ``(A, S, S)``, ``O`` ``(A, S, Z)``;
    steps concatenated, run ``r`` being ``offsets[r]:offsets[r+1]`` from belief ``starts[r]``;
    ``label_of[t]`` the row of ``masks`` for step ``t`` (``-1``: unlabeled).

    With ``factors`` (:func:`factor_steps`) the transitions run component by component, else as
    dense products; runs are taken in chunks of about :data:`CHUNK` steps, whose expected
    counts are matrix products (BLAS)."""
    A, S, Z = O.shape
    R = offsets.size - 1
    xi, gz = np.zeros((A, S, S)), np.zeros((A, S, Z))
    loglik, impossible = np.zeros(R), np.full(R, -1, dtype=np.int64)
    if factors is None:
        factors = Factors(np.zeros(A + 1, dtype=np.int64), np.zeros(0, dtype=np.int64),
                          np.zeros(0, dtype=np.int64), np.zeros((0, S, 1)), np.ones(A, bool))
    F = (factors.first, factors.stride, factors.size, factors.table, factors.dense)
    OT = np.ascontiguousarray(O.transpose(0, 2, 1))
    masks = masks if masks.size else np.zeros((1, S))
    r = 0
    while r < R:
        end = r + 1
        while end < R and offsets[end + 1] - offsets[r] <= CHUNK:
            end += 1
        lo, hi = offsets[r], offsets[end]
        n = hi - lo
        prev, weighted, gamma = np.empty((n, S)), np.empty((n, S)), np.empty((n, S))
        scale = np.empty(n)
        chunk_ll, chunk_bad = np.zeros(end - r), np.full(end - r, -1, dtype=np.int64)
        acts, obs = actions[lo:hi], observations[lo:hi]
        _passes(T, *F, OT, acts, obs, offsets[r:end + 1] - lo, starts[r:end],
                label_of[lo:hi], masks, prev, weighted, gamma, scale, chunk_ll, chunk_bad)
        loglik[r:end] = chunk_ll
        impossible[r:end] = np.where(chunk_bad >= 0, chunk_bad + lo, -1)
        ok = np.repeat(chunk_bad < 0, np.diff(offsets[r:end + 1]))
        if ok.any():
            _accumulate(T, acts[ok], obs[ok], prev[ok], weighted[ok], gamma[ok], xi, gz)
        r = end
    return Expectations(loglik, xi, gz, impossible)


def forward_backward_reference(T: np.ndarray, O: np.ndarray, actions: np.ndarray,
                               observations: np.ndarray, offsets: np.ndarray,
                               starts: np.ndarray, label_of: np.ndarray,
                               masks: np.ndarray, factors: Factors | None = None
                               ) -> Expectations:
    """:func:`forward_backward` in plain numpy: the emissions of all steps gathered at once, a
    Python loop over steps doing one BLAS matrix-vector product each way, and the expected
    transitions as one matrix product per run and action (``factors`` is not used)."""
    A, S, Z = O.shape
    R = offsets.size - 1
    xi, gz = np.zeros((A, S, S)), np.zeros((A, S, Z))
    loglik, impossible = np.zeros(R), np.full(R, -1, dtype=np.int64)
    emit_all = np.where(observations[:, None] >= 0,
                        O[actions, :, np.maximum(observations, 0)], 1.0)
    labeled = label_of >= 0
    emit_all[labeled] *= masks[label_of[labeled]]
    for r in range(R):
        first, last = offsets[r], offsets[r + 1]
        n = last - first
        acts, emit = actions[first:last], emit_all[first:last]
        alpha = np.empty((n + 1, S))
        scale = np.empty(n)
        alpha[0] = starts[r]
        for t in range(n):
            nxt = (alpha[t] @ T[acts[t]]) * emit[t]
            scale[t] = nxt.sum()
            if not scale[t] > 0:
                impossible[r], loglik[r] = first + t, -np.inf
                break
            alpha[t + 1] = nxt / scale[t]
        if impossible[r] >= 0:
            continue
        loglik[r] = np.log(scale).sum()
        beta = np.empty((n + 1, S))
        beta[n] = 1.0
        for t in range(n - 1, -1, -1):
            beta[t] = T[acts[t]] @ (emit[t] * beta[t + 1] / scale[t])
        weighted = emit * beta[1:] / scale[:, None]
        gamma = alpha[1:] * beta[1:]
        obs = observations[first:last]
        for a in np.unique(acts):
            at = acts == a
            xi[a] += T[a] * (alpha[:-1][at].T @ weighted[at])
            seen = at & (obs >= 0)
            np.add.at(gz[a].T, obs[seen], gamma[seen])
    return Expectations(loglik, xi, gz, impossible)
