"""Compiled belief updates for dense models whose transitions factor: the plan and the kernels.

``T[a]`` of a model of independent components is a Kronecker product of small factors (the
robot model's FP: 2 x 4 x 4 x 2 x 2 states). ``b T[a]`` is then a chain of passes, one per
group of factors, each a small matrix applied along one axis of ``b`` seen as an
``(outer, k, inner)`` array: ``S * k`` multiply-adds per pass instead of ``S**2`` in all.
:func:`plan` groups the factors so that every pass runs on whole machine vectors (the axis
pass over ``inner`` contiguous numbers, the last one as row updates over ``k``), and takes a
transition that does not factor as one sparse pass when it is sparse enough. A kernel then
runs the passes, multiplies by the observation's column and normalizes, one belief at a time
inside one compiled call (``parallel``: the batch's beliefs spread over the cores).

The model's numbers travel as two flat arrays, ``ints`` and ``floats``, since each array given
to a compiled function costs about 0.4 us to pass: the single update stays near 1 us.
"""

from __future__ import annotations

import contextlib
import itertools
import os
import types
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numba
import numba.core.config
import numpy as np

from vigia.belief._lanes import (
    CONTRACT,
    TILE,
    least,
    row1,
    row1_add,
    row2,
    row3,
    row4,
    row4_add,
)
from vigia.belief._vector import (
    BLOCK_SPARSE,
    MIN_NORMALIZER,
    MIX_SIZES,
    STACK_STATES,
    XOR_SHAPES,
    peek,
    vector_check,
    vector_update,
)

# Threads that wait for work sleep rather than spin (GNU OpenMP reads this when numba first
# loads its OpenMP layer; a value set by the user stands): on a shared machine the spinning
# threads took the CPU time of the working ones, the parallel batch ran 3 times slower than
# the serial one (measured at load 3.6 on 2 cores); sleeping costs a wake-up per batch.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

#: Pass kinds: along an axis with ``inner`` > 1 (vectorized over inner), along the last axis
#: (rows of ``k``, vectorized over the factor's row), or one sparse product (no factors).
AXIS, LAST, SPARSE = 0, 1, 2
#: A transition that does not factor runs as a sparse pass below this fraction of non-zeros;
#: above it the caller multiplies with BLAS.
SPARSE_PASS_DENSITY = 0.1
#: Numbers in one machine vector (AVX2: 4 doubles): the cost model's unit.
LANES = 4
#: An axis pass vectorizes over at least this many contiguous numbers (measured: inner 4
#: runs about as slowly as scalar code, inner 16 at vector speed).
VECTOR_INNER = 16
#: How far from 1 a belief passed in may sum (updates renormalize, so theirs are within 1e-12);
#: :func:`vigia.belief.exact.as_beliefs` refuses others with a typed error.
BELIEF_TOLERANCE = 1e-6
#: ``ints`` header: A, Z, S, then A + 1 pass offsets (per action), then the passes' fields.
HEADER = 3
PASS_FIELDS = 7  # outer, k, inner, kind, first value, end of values, first (l, j) in ints
# Indices are unsigned in the kernels: a signed index gets a check for negative values that
# keeps the compiler from vectorizing (measured 3 times slower); these are their constants.
_0, _1, _2, _H, _F = (np.uint64(v) for v in (0, 1, 2, HEADER, PASS_FIELDS))
_AXIS, _LAST, _SPARSE = (np.uint64(v) for v in (AXIS, LAST, SPARSE))


def kronecker_factors(T: np.ndarray, tol: float = 1e-13) -> tuple[np.ndarray, np.ndarray] | None:
    """``(F, G)`` with ``kron(F, G) == T`` within ``tol`` entrywise, ``F`` as small as the
    fewest multiply-adds allow, or None where ``T`` is no such product.

    ``T[i*n + k, j*n + l] = F[i, j] G[k, l]``: with ``(r, c)`` the largest entry, ``F`` is
    read off the entries ``(i*n + r % n, j*n + c % n)`` and ``G`` off the block of ``(r, c)``;
    a few hundred entries reject most sizes before the full comparison.
    """
    S = T.shape[0]
    r, c = np.unravel_index(np.argmax(T), T.shape)
    probe = np.random.default_rng(0).integers(S, size=(2, 256))
    sizes = sorted((m for m in range(2, S) if S % m == 0), key=lambda m: (m + S // m, m))
    for m in sizes:
        n = S // m
        F = T[r % n::n, c % n::n] / T[r, c]
        G = T[(r // n) * n:(r // n + 1) * n, (c // n) * n:(c // n + 1) * n]
        rows, cols = probe
        guess = F[rows // n, cols // n] * G[rows % n, cols % n]
        if np.abs(guess - T[rows, cols]).max() > tol:
            continue
        if np.abs(np.kron(F, G) - T).max() <= tol:
            return np.ascontiguousarray(F), np.ascontiguousarray(G)
    return None


def kronecker_chain(T: np.ndarray, tol: float = 1e-13) -> list[np.ndarray]:
    """Factors ``[F1, ..., Fm]`` with ``kron(F1, ..., Fm) == T`` within ``tol``, as many as
    :func:`kronecker_factors` finds splitting again and again; ``[T]`` where none."""
    found = kronecker_factors(T)
    if found is None:
        return [T]
    chain = kronecker_chain(found[0]) + kronecker_chain(found[1])
    # Each factor scaled to rows of sum 1 where it has such rows (the product's scale goes to
    # the last), so that a factor that changes nothing is exactly the identity.
    for i, f in enumerate(chain[:-1]):
        scale = f[0].sum()
        if not scale > 0:
            continue
        chain[i], chain[-1] = f / scale, chain[-1] * scale
        if np.abs(chain[i] - np.eye(len(f))).max() <= tol:
            chain[i] = np.eye(len(f))
    product = chain[0]
    for f in chain[1:]:
        product = np.kron(product, f)
    return chain if np.abs(product - T).max() <= tol else [T]


@dataclass(frozen=True)
class Pass:
    """``y[o, j, i] = sum_l f[l, j] x[o, l, i]`` for ``x`` seen as ``(outer, k, inner)``."""

    outer: int
    factor: np.ndarray
    inner: int
    kind: int

    @property
    def cost(self) -> float:
        """Machine-vector operations (the cost model :func:`plan` minimizes): an axis pass
        over fewer than ``VECTOR_INNER`` numbers runs scalar; the last pass is a BLAS product
        in a batch."""
        k = len(self.factor)
        if self.kind == SPARSE:
            return 2.0 * np.count_nonzero(self.factor)
        if self.kind == LAST:
            return self.outer * k * k / (2 * LANES)
        nnz = np.count_nonzero(self.factor)
        if self.inner < VECTOR_INNER:
            return self.outer * nnz * self.inner
        return self.outer * nnz * self.inner / LANES + 2 * self.outer * k


def plan(T: np.ndarray, chain: list[np.ndarray] | None = None) -> list[Pass] | None:
    """The passes that compute ``b T`` cheapest (factors that are identities need none), or
    None where plain BLAS is cheaper (a dense transition without factors). ``chain``:
    :func:`kronecker_chain` ``(T)`` where known."""
    S = len(T)
    chain = kronecker_chain(T) if chain is None else chain
    if len(chain) == 1:
        if np.count_nonzero(T) > SPARSE_PASS_DENSITY * S * S:
            return None
        return [Pass(1, T, 1, SPARSE)]
    best: list[Pass] | None = None
    for cuts in itertools.product((False, True), repeat=len(chain) - 1):
        groups, current = [], chain[0]
        for cut, f in zip(cuts, chain[1:], strict=True):
            if cut:
                groups.append(current)
                current = f
            else:
                current = np.kron(current, f)
        groups.append(current)
        passes, outer = [], 1
        for g in groups:
            inner = S // (outer * len(g))
            if not np.array_equal(g, np.eye(len(g))):
                passes.append(Pass(outer, g, inner, LAST if inner == 1 else AXIS))
            outer *= len(g)
        if best is None or sum(p.cost for p in passes) < sum(p.cost for p in best):
            best = passes
    return best


def tile_plan(T: np.ndarray, chain: list[np.ndarray] | None = None) -> list[Pass] | None:
    """The passes of the tile kernel: every Kronecker factor of ``T`` that is no identity its
    own pass (on a tile each costs ``S / k`` times its non-zeros in lane operations, whatever
    its stride, so that merging factors never pays), a sparse ``T`` without factors one pass;
    None for a dense ``T`` without factors. ``chain`` as for :func:`plan`."""
    S = len(T)
    chain = kronecker_chain(T) if chain is None else chain
    if len(chain) == 1:
        return None if np.count_nonzero(T) > SPARSE_PASS_DENSITY * S * S else [
            Pass(1, T, 1, SPARSE)]
    passes, outer = [], 1
    for f in chain:
        if not np.array_equal(f, np.eye(len(f))):
            passes.append(Pass(outer, f, S // (outer * len(f)), AXIS))
        outer *= len(f)
    return passes


def _flat(plans: list[list[Pass]] | list[list[Pass] | None]) -> tuple[list[Pass], np.ndarray]:
    """Every action's passes in one list (None: none), and the ``A + 1`` offsets where each
    action's begin."""
    passes = [p for ps in plans for p in (ps or [])]
    return passes, np.cumsum([0] + [len(ps or []) for ps in plans])


def _table(plans: list[list[Pass]] | list[list[Pass] | None], columns: np.ndarray,
           num_observations: int, fields: int,
           encode: Callable[[Pass, int, int], tuple[tuple[int, ...], np.ndarray, np.ndarray]]
           ) -> tuple[np.ndarray, np.ndarray]:
    """The layout every kernel's table shares, as ``(ints, floats)``: ``ints`` = ``A, Z, S``,
    the ``A + 1`` offsets into the passes, ``fields`` numbers per pass, then each pass's further
    integers; ``floats`` = ``columns`` (the observation columns ``(A * Z, S)``, for the vector
    kernel with their likelihoods after them), then each pass's numbers.
    ``encode(p, value_at, extra_at)`` gives a pass's row, further integers and numbers, given
    where its numbers and further integers will start."""
    A = len(plans)
    passes, offsets = _flat(plans)
    rows, extra, values = [], [], [columns.ravel()]
    value_at, extra_at = columns.size, HEADER + A + 1 + fields * len(passes)
    for p in passes:
        row, more, numbers = encode(p, value_at, extra_at)
        rows.append(row)
        extra.append(more)
        values.append(numbers)
        value_at += len(numbers)
        extra_at += len(more)
    ints = np.concatenate([[A, num_observations, columns.shape[1]], offsets,
                           np.array(rows, dtype=np.int64).reshape(-1), *extra]).astype(np.uint64)
    return ints, np.concatenate(values)


def pack(plans: list[list[Pass] | None], columns: np.ndarray, num_observations: int
         ) -> tuple[np.ndarray, np.ndarray]:
    """The plans of every action and the observation columns as ``(ints, floats)``
    (:func:`_table`).

    ``ints``: ``A, Z, S``; ``A + 1`` offsets into the passes (an action without a plan has
    none); per pass ``outer, k, inner, kind, first, end``; then the entries' ``l`` and ``j``.
    ``floats``: the columns ``(A * Z, S)``, then the entries' values ``f[l, j]`` (LAST passes:
    the dense factor row by row, so ``first..end`` are ``k * k`` values and no ``l, j``).
    """

    def encode(p: Pass, value_at: int, lj_at: int
               ) -> tuple[tuple[int, ...], np.ndarray, np.ndarray]:
        if p.kind == LAST:
            entries = p.factor.ravel()
            l = j = np.zeros(0, dtype=np.int64)  # the factor is dense, row by row
        else:
            l, j = np.nonzero(p.factor)
            order = np.lexsort((l, j))  # by output index: each output's sum in one place
            l, j = l[order], j[order]
            entries = p.factor[l, j]
        row = (p.outer, len(p.factor), p.inner, p.kind, value_at, value_at + len(entries), lj_at)
        return row, np.stack([l, j], axis=1).ravel(), entries

    return _table(plans, columns, num_observations, PASS_FIELDS, encode)


@numba.njit(cache=True, nogil=True, inline="always")
def _passes(source, at, ints, floats, first, end, x, y, out, out_at):  # pragma: no cover
    """Passes ``first..end`` of the table on the belief ``source[at:at + S]``, into
    ``out[out_at:out_at + S]``, with ``x`` and ``y`` (size S) as work space (a copy where
    there are none)."""
    S = ints[_2]
    if first == end:
        for s in range(S):
            out[out_at + s] = source[at + s]
        return
    for p in range(first, end):
        row = _H + ints[_0] + _1 + _F * p
        outer, k, inner, kind = ints[row], ints[row + _1], ints[row + _2], ints[row + _H]
        e0, e1, lj = ints[row + np.uint64(4)], ints[row + np.uint64(5)], ints[row + np.uint64(6)]
        if p == end - _1:
            target, base = out, out_at
        else:
            target, base = (x, _0) if (end - _1 - p) % _2 == _1 else (y, _0)
        if kind == _LAST and k % _T == _0:  # rows of TILE numbers: vectorized helpers
            _last_rows(source, at, target, base, outer, k, e0, floats)
        elif kind != _LAST and inner % _T == _0:
            _tile_pass(source, at, target, base, ints, floats, p, _1)
        elif kind == _LAST:  # y[o, :] += x[o, l] * f[l, :]
            for s in range(S):
                target[base + s] = 0.0
            for o in range(outer):
                row_in, row_out = at + o * k, base + o * k
                for l in range(k):
                    c = source[row_in + l]
                    if c != 0.0:
                        f = e0 + l * k
                        for j in range(k):
                            target[row_out + j] += c * floats[f + j]
        else:  # AXIS, or SPARSE with outer = inner = 1: y[o, j, :] += f[l, j] x[o, l, :]
            for s in range(S):
                target[base + s] = 0.0
            span = k * inner
            for o in range(outer):
                block_in, block_out = at + o * span, base + o * span
                for e in range(e1 - e0):
                    v = floats[e0 + e]
                    src = block_in + ints[lj + _2 * e] * inner
                    dst = block_out + ints[lj + _2 * e + _1] * inner
                    for i in range(inner):
                        target[dst + i] += v * source[src + i]
        source, at = target, base


@numba.njit(cache=True, nogil=True, inline="always")
def normalizable(total):  # pragma: no cover (compiled)
    """Whether the kernels divide the observation's probability ``total`` out (see
    :data:`MIN_NORMALIZER`); else the row fails (status 1) and the caller takes the careful
    way."""
    return total > MIN_NORMALIZER and total < np.inf


@numba.njit(cache=True, nogil=True, inline="always")
def _observe(out, at, floats, column, S):  # pragma: no cover (compiled)
    """``out[at:at + S] *= floats[column:column + S]``, normalized; the sum before
    normalizing (not :func:`normalizable`: ``out`` keeps the unnormalized product)."""
    total = 0.0
    for s in range(S):
        v = out[at + s] * floats[column + s]
        out[at + s] = v
        total += v
    if normalizable(total):
        scale = 1.0 / total
        for s in range(S):
            out[at + s] *= scale
    return total


@numba.njit(cache=True, nogil=True)
def update_one(belief, a, z, ints, floats, out):  # pragma: no cover (compiled)
    """Eq. 6 for one belief into ``out``: the observation's probability (0 or not finite where
    the update failed), or -1 where ``a`` has no passes, -2 for an index out of range or a
    belief that is no distribution."""
    A, Z, S = ints[0], ints[1], ints[2]
    if a < 0 or a >= A or z < 0 or z >= Z or belief.shape[0] != S or out.shape[0] != S:
        return -2.0
    total, least = 0.0, 0.0
    for s in range(S):
        total += belief[s]
        least = min(least, belief[s])
    if not abs(total - 1.0) <= BELIEF_TOLERANCE or least < 0.0:  # NaN too: the caller explains
        return -2.0
    ua, uz = np.uint64(a), np.uint64(z)
    first, end = ints[_H + ua], ints[_H + ua + _1]
    if first == end:
        return -1.0
    work = np.empty(2 * S)
    _passes(belief, _0, ints, floats, first, end, work[:S], work[S:], out, _0)
    return _observe(out, _0, floats, (ua * Z + uz) * S, S)


def serial_twin(fn: types.FunctionType) -> types.FunctionType:
    """A copy of ``fn`` under the name ``<name>_serial``, for its compilation without
    ``parallel``: numba's cache keys a compilation by the function's name and signature, not
    by its options, so two compilations of one function share one cache entry and the second
    loads the first one's code (found here: the parallel tile kernel ran its serial code)."""
    name = fn.__name__ + "_serial"
    twin = types.FunctionType(fn.__code__.replace(co_name=name, co_qualname=name),
                              fn.__globals__, name, fn.__defaults__, fn.__closure__)
    twin.__qualname__, twin.__doc__ = name, fn.__doc__
    return twin


def _update_group(source, source_rows, a, observations, skip_last, observe, ints, floats, out,
                 out_rows, status, chunks):  # pragma: no cover (compiled)
    """Eq. 6 for beliefs of one action ``a``: ``source[source_rows[k]]`` (the beliefs, or
    their products with the last pass where ``skip_last``) into ``out[out_rows[k]]``, the
    observation ``observations[k]``; ``status[k]`` 0 done, 1 failed (impossible or not
    finite: the caller explains). Action ``a`` without passes: ``source`` holds the
    predictions. Not ``observe``: the predictions only. The group's beliefs go to the threads
    in ``chunks`` chunks."""
    Z, S = ints[1], ints[2]
    ua = np.uint64(a)
    first, end = ints[_H + ua], ints[_H + ua + _1]
    if skip_last and end > first:
        end -= _1
    K = source_rows.shape[0]
    flat_in, flat_out = source.ravel(), out.ravel()
    for c in numba.prange(chunks):
        work = np.empty(2 * S)
        x, y = work[:S], work[S:]
        for k in range(c * K // chunks, (c + 1) * K // chunks):
            at, out_at = np.uint64(source_rows[k]) * S, np.uint64(out_rows[k]) * S
            _passes(flat_in, at, ints, floats, first, end, x, y, flat_out, out_at)
            if not observe:
                continue
            total = _observe(flat_out, out_at, floats, (ua * Z + np.uint64(observations[k])) * S,
                             S)
            status[k] = 0 if normalizable(total) else 1


#: The group update compiled twice: spread over the cores, and in the calling thread for small
#: groups (waking the threads costs more than a few beliefs take; on a loaded machine, much more).
update_group = numba.njit(cache=True, nogil=True, parallel=True)(_update_group)
update_group_serial = numba.njit(cache=True, nogil=True)(serial_twin(_update_group))
#: Groups of fewer beliefs than this run in the calling thread.
PARALLEL_GROUP = 512


@numba.njit(cache=True, nogil=True)
def group_by_action(actions, observations, A, Z):  # pragma: no cover (compiled)
    """``(order, bounds)``: the rows of each action ``a`` are ``order[bounds[a]:bounds[a+1]]``
    in their order; ``bounds[0] = -1`` where an action or an observation is out of range."""
    B = actions.shape[0]
    bounds = np.zeros(A + 1, dtype=np.int64)
    order = np.empty(B, dtype=np.int64)
    for i in range(B):
        if actions[i] < 0 or actions[i] >= A or observations[i] < 0 or observations[i] >= Z:
            bounds[0] = -1
            return order, bounds
        bounds[actions[i] + 1] += 1
    for a in range(A):
        bounds[a + 1] += bounds[a]
    at = bounds[:-1].copy()
    for i in range(B):
        order[at[actions[i]]] = i
        at[actions[i]] += 1
    return order, bounds


# -- the tile kernel: a batch, TILE beliefs of one (action, observation) at a time --------------


@contextlib.contextmanager
def slp_vectorized() -> Iterator[None]:
    """Numba with LLVM's SLP vectorizer on (off by default) inside the block: what compiles
    there packs the tile kernel's lane statements (:mod:`vigia.belief._lanes`) into machine
    vectors (measured 2 to 3 times faster than without)."""
    before = numba.core.config.SLP_VECTORIZE
    numba.core.config.SLP_VECTORIZE = 1
    try:
        yield
    finally:
        numba.core.config.SLP_VECTORIZE = before


_T, _3, _4, _8 = np.uint64(TILE), np.uint64(3), np.uint64(4), np.uint64(8)


@numba.njit(cache=True, nogil=True, inline="always")
def _zero_row(dst, d):  # pragma: no cover (compiled)
    for w in range(_T):
        dst[d + w] = 0.0


@numba.njit(cache=True, nogil=True, fastmath=CONTRACT, inline="always")
def _tile_pass(src, at, dst, base, ints, floats, p, lanes):  # pragma: no cover (compiled)
    """Pass ``p`` (entries sorted by output ``j``) from ``src[at:]`` into ``dst[base:]``, in
    rows of ``TILE`` numbers: on a tile (``lanes`` = ``TILE``), or on one belief whose pass
    has ``inner`` a multiple of ``TILE`` (``lanes`` 1). Each output row is computed once from
    its entries' input rows, up to four per helper."""
    row = _H + ints[_0] + _1 + _F * p
    outer, k, inner = ints[row], ints[row + _1], ints[row + _2]
    e0, e1, lj = ints[row + _4], ints[row + np.uint64(5)], ints[row + _2 * _3]
    n_entries = e1 - e0
    span = inner * lanes
    for o in range(outer):
        e = _0
        for j in range(k):
            f = e
            while f < n_entries and ints[lj + _2 * f + _1] == j:
                f += _1
            n = f - e
            d = base + o * k * span + j * span
            off = at + o * k * span
            if n == _0:  # an output no entry reaches
                for i in range(span):
                    dst[d + i] = 0.0
                continue
            s0, v0 = off + ints[lj + _2 * e] * span, floats[e0 + e]
            if n == _1:
                for i in range(_0, span, _T):
                    row1(dst, d + i, src, s0 + i, v0)
            elif n == _2:
                s1, v1 = off + ints[lj + _2 * e + _2] * span, floats[e0 + e + _1]
                for i in range(_0, span, _T):
                    row2(dst, d + i, src, s0 + i, s1 + i, v0, v1)
            elif n == _3:
                s1, v1 = off + ints[lj + _2 * e + _2] * span, floats[e0 + e + _1]
                s2, v2 = off + ints[lj + _2 * e + _4] * span, floats[e0 + e + _2]
                for i in range(_0, span, _T):
                    row3(dst, d + i, src, s0 + i, s1 + i, s2 + i, v0, v1, v2)
            else:
                for i in range(_0, span, _T):
                    _many(dst, d + i, src, ints, floats, e0, lj, e, f, off + i, span)
            e = f


@numba.njit(cache=True, nogil=True, fastmath=CONTRACT, inline="always")
def _many(dst, d, src, ints, floats, e0, lj, e, f, off, span):  # pragma: no cover (compiled)
    """Output row ``d`` from entries ``e..f`` (four or more): four at a time, then one."""
    g = e
    while g + _4 <= f:
        q = lj + _2 * g
        s0, s1 = off + ints[q] * span, off + ints[q + _2] * span
        s2, s3 = off + ints[q + _4] * span, off + ints[q + _2 * _3] * span
        v0, v1, v2, v3 = (floats[e0 + g], floats[e0 + g + _1], floats[e0 + g + _2],
                          floats[e0 + g + _3])
        if g == e:
            row4(dst, d, src, s0, s1, s2, s3, v0, v1, v2, v3)
        else:
            row4_add(dst, d, src, s0, s1, s2, s3, v0, v1, v2, v3)
        g += _4
    while g < f:
        row1_add(dst, d, src, off + ints[lj + _2 * g] * span, floats[e0 + g])
        g += _1


@numba.njit(cache=True, nogil=True, fastmath=CONTRACT, inline="always")
def _last_rows(src, at, dst, base, outer, k, e0, floats):  # pragma: no cover (compiled)
    """A LAST pass whose ``k`` is a multiple of ``TILE``, ``y[o, :] = sum_l x[o, l] f[l, :]``
    from ``src[at:]`` into ``dst[base:]``: each output row of ``TILE`` numbers from the
    factor's rows (``floats[e0:]``, row by row), four at a time."""
    for o in range(outer):
        x, y = at + o * k, base + o * k
        for c in range(_0, k, _T):
            f = e0 + c
            row4(dst, y + c, floats, f, f + k, f + _2 * k, f + _3 * k,
                 src[x], src[x + _1], src[x + _2], src[x + _3])
            for l in range(_4, k, _4):
                g = f + l * k
                row4_add(dst, y + c, floats, g, g + k, g + _2 * k, g + _3 * k,
                         src[x + l], src[x + l + _1], src[x + l + _2], src[x + l + _3])


@numba.njit(cache=True, nogil=True, fastmath=CONTRACT, inline="always")
def _observe_tile(x, floats, column, S, tot):  # pragma: no cover (compiled)
    """The tile ``x`` times the observation's column ``floats[column:column + S]`` in place;
    ``tot`` the sum of each lane."""
    _zero_row(tot, _0)
    for s in range(S):
        q = s * _T
        row1(x, q, x, q, floats[column + s])
        row1_add(tot, _0, x, q, 1.0)


@numba.njit(cache=True, nogil=True, fastmath=CONTRACT, inline="always")
def _tile_in(flat_in, order, start, count, S, x, checks):  # pragma: no cover (compiled)
    """Beliefs ``order[start:start + count]`` of ``flat_in`` (rows of ``S``) into the tile
    ``x``, state-major, the lanes past ``count`` a point mass; ``checks[w]`` 1.0 where lane
    ``w`` is no distribution (see :data:`BELIEF_TOLERANCE`), else 0.0. ``checks`` holds three
    rows of ``TILE``."""
    for w in range(count):
        at = np.uint64(order[start + w]) * S
        for s in range(S):
            x[s * _T + w] = flat_in[at + s]
    for w in range(count, _T):
        x[w] = 1.0
        for s in range(_1, S):
            x[s * _T + w] = 0.0
    total, low = checks[_T:], checks[_2 * _T:]
    _zero_row(total, _0)
    _zero_row(low, _0)
    for s in range(S):
        row1_add(total, _0, x, s * _T, 1.0)
        least(low, _0, x, s * _T)
    for w in range(_T):
        checks[w] = 0.0 if abs(total[w] - 1.0) <= BELIEF_TOLERANCE and low[w] >= 0.0 else 1.0


@numba.njit(cache=True, nogil=True, fastmath=CONTRACT, inline="always")
def _tile_out(x, floats, column, S, scale, checks, rows, order, start, count, flat_out, status
              ):  # pragma: no cover (compiled)
    """The tile ``x`` observed (column ``floats[column:]``) and normalized, lane ``w`` into
    row ``order[start + w]`` of ``flat_out`` (rows of ``S``; ``rows`` gets their offsets), with
    its status: 1 where the observation failed (impossible or not finite), plus 2 where
    ``checks[w]`` says the belief was no distribution. State by state, so that the reads are
    contiguous: a gather of strided reads (lane by lane) ran 2 to 3 times slower here."""
    _observe_tile(x, floats, column, S, scale)
    for w in range(_T):
        total = scale[w]
        done = normalizable(total)
        scale[w] = 1.0 / total if done else 1.0
        if w < count:
            rows[w] = np.uint64(order[start + w]) * S
            status[order[start + w]] = (0 if done else 1) + (2 if checks[w] != 0.0 else 0)
    for s in range(S):
        q = s * _T
        for w in range(count):
            flat_out[rows[w] + s] = x[q + w] * scale[w]


def _update_tiles(beliefs, order, tiles, ints, floats, out, status, chunks
                  ):  # pragma: no cover (compiled)
    """Eq. 6 for a batch grouped into tiles (:func:`tile_batch`): tile ``t`` is the beliefs
    ``order[tiles[t, 0]:][:tiles[t, 1]]``, all of action and observation ``tiles[t, 2] = a * Z
    + z``; each is copied into a state-major tile, takes the action's passes, is observed and
    normalized, and goes back into ``out`` at its row; ``status[row]`` 0 done, else 1 where
    the observation failed (impossible or not finite), plus 2 where the belief is no
    distribution (the caller explains). The tiles go to the threads in ``chunks``
    chunks."""
    Z, S = ints[_1], ints[_2]
    size = S * _T
    n_tiles = tiles.shape[0]
    flat_in, flat_out = beliefs.ravel(), out.ravel()
    for c in numba.prange(chunks):
        work = np.empty(_2 * size + _4 * _T)
        x, y = work[:size], work[size:2 * size]
        tot, checks = work[2 * size:2 * size + _T], work[2 * size + _T:]
        rows = np.empty(_T, dtype=np.uint64)
        for t in range(c * n_tiles // chunks, (c + 1) * n_tiles // chunks):
            start, count, key = np.uint64(tiles[t, 0]), np.uint64(tiles[t, 1]), np.uint64(
                tiles[t, 2])
            _tile_in(flat_in, order, start, count, S, x, checks)
            a = key // Z
            src, dst = x, y
            for p in range(ints[_H + a], ints[_H + a + _1]):
                _tile_pass(src, _0, dst, _0, ints, floats, p, _T)
                src, dst = dst, src
            _tile_out(src, floats, key * S, S, tot, checks, rows, order, start, count, flat_out,
                      status)


#: The tile kernel compiled twice, as the group update: spread over the cores, and serial.
update_tiles = numba.njit(cache=True, nogil=True, parallel=True, fastmath=CONTRACT)(_update_tiles)
update_tiles_serial = numba.njit(cache=True, nogil=True, fastmath=CONTRACT)(
    serial_twin(_update_tiles))


@numba.njit(cache=True, nogil=True)
def tile_batch(actions, observations, A, Z):  # pragma: no cover (compiled)
    """``(order, tiles)`` for :func:`update_tiles`: the rows sorted by ``a * Z + z`` (stable),
    cut into tiles of at most ``TILE`` rows of one key; ``tiles`` empty with ``order[0] = -1``
    where an action or an observation is out of range (then ``len(order) > 0``)."""
    B = actions.shape[0]
    order = np.empty(B, dtype=np.int64)
    counts = np.zeros(A * Z + 1, dtype=np.int64)
    for i in range(B):
        if actions[i] < 0 or actions[i] >= A or observations[i] < 0 or observations[i] >= Z:
            order[0] = -1
            return order, np.empty((0, 3), dtype=np.int64)
        counts[actions[i] * Z + observations[i] + 1] += 1
    n_tiles = 0
    for key in range(A * Z):
        n_tiles += (counts[key + 1] + TILE - 1) // TILE
        counts[key + 1] += counts[key]
    at = counts[:-1].copy()
    for i in range(B):
        key = actions[i] * Z + observations[i]
        order[at[key]] = i
        at[key] += 1
    tiles = np.empty((n_tiles, 3), dtype=np.int64)
    t = 0
    for key in range(A * Z):
        for first in range(counts[key], counts[key + 1], TILE):
            tiles[t, 0], tiles[t, 1], tiles[t, 2] = first, min(TILE, counts[key + 1] - first), key
            t += 1
    return order, tiles


# -- the vector kernel: one belief at a time on whole AVX-512 registers (vigia.belief._vector) ----

#: Numbers per register of the vector kernel: it runs models of a multiple of this many states.
VECTOR_LANES = 8
#: Models up to this many states may take a factor of a shape without code as a block-sparse
#: pass of the whole matrix (built dense first: ``S * S`` numbers).
VECTOR_EXPAND_STATES = 1024
#: Fields per pass in the vector kernel's table: key, inner or sparse starts, table offset.
VECTOR_FIELDS = 3


def entry_point(dispatcher: numba.core.registry.CPUDispatcher, *args: object
                ) -> Callable[..., object]:
    """``dispatcher`` compiled (or read from its cache) for the types of ``args``, called once
    with them, and its compiled function for exactly those types: calling that skips numba's
    dispatch on the arguments' types (about 0.4 us of a single update on the loaded 2-core
    machine). It converts its arguments without checking them, so every call must pass the
    same types (arrays of the same dtype, dimensions and layout; ints)."""
    dispatcher(*args)
    return dispatcher.overloads[tuple(numba.typeof(a) for a in args)].entry_point


def vector_plan(T: np.ndarray, chain: list[np.ndarray] | None = None) -> list[Pass] | None:
    """The passes of the vector kernel for ``b T``: every Kronecker factor of ``T`` that is
    no identity its own pass, an :data:`AXIS` pass where :mod:`vigia.belief._vector` has code
    for its shape, else a :data:`SPARSE` pass of the whole ``S x S`` matrix it is (``T``
    itself where it has no factors). None where that would be slower than the BLAS products
    of the kernels before: a transition without factors that is dense (more than
    :data:`SPARSE_PASS_DENSITY` non-zeros), or a factor to expand past
    :data:`VECTOR_EXPAND_STATES` states. ``chain`` as for :func:`plan`."""
    S = len(T)
    chain = kronecker_chain(T) if chain is None else chain
    if len(chain) == 1:
        if np.count_nonzero(T) > SPARSE_PASS_DENSITY * S * S:
            return None
        return [Pass(1, np.asarray(T), 1, SPARSE)]
    passes, outer = [], 1
    for f in chain:
        k = len(f)
        inner = S // (outer * k)
        if not np.array_equal(f, np.eye(k)):
            if (k, inner) in XOR_SHAPES or (inner % VECTOR_LANES == 0 and k in MIX_SIZES):
                passes.append(Pass(outer, f, inner, AXIS))
            elif S > VECTOR_EXPAND_STATES:
                return None
            else:
                passes.append(Pass(1, np.kron(np.kron(np.eye(outer), f), np.eye(inner)), 1,
                                   SPARSE))
        outer *= k
    return passes


def _xor_table(p: Pass) -> np.ndarray:
    """``C[t, r, w] = f[j ^ t, j]`` for lane ``w`` of register ``r`` of a block, ``j`` the
    axis index of its state ``8 r + w``."""
    k, registers = len(p.factor), max(1, len(p.factor) * p.inner // VECTOR_LANES)
    s = np.arange(registers * VECTOR_LANES)
    j = (s // p.inner) % k
    return np.stack([p.factor[j ^ t, j] for t in range(k)])


def pack_vector(plans: list[list[Pass]], columns: np.ndarray, likelihoods: np.ndarray,
                num_observations: int) -> tuple[np.ndarray, np.ndarray]:
    """The vector kernel's table of every action's passes (:func:`vector_plan`), the
    observation columns and their likelihoods, as ``(ints, floats)`` (:func:`_table`).

    ``ints``: ``A, Z, S``; ``A + 1`` offsets into the passes; per pass ``key, a, table``
    (:func:`vigia.belief._vector.vector_update`); then each block-sparse pass's ``S / 8 + 1``
    starts and its entries' rows. ``floats``: the columns ``(A * Z, S)``; the likelihoods
    ``(A * Z, S)``, row ``a * Z + z`` ``T[a] @ O[a][:, z]`` (the probability of ``z`` after
    ``a`` from each state: a belief's product with it is eq. 6's normalizer, which the C
    kernel takes before the passes instead of summing their product after them; the numba
    kernel does not read them); then the passes' tables: a mix pass's factor row by row, a xor
    pass's ``C`` (:func:`_xor_table`), a block-sparse pass's eight values per entry (row ``l``,
    register ``b``: ``M[l, 8b:8b + 8]``).
    """
    S = columns.shape[1]
    none = np.zeros(0, dtype=np.int64)

    def encode(p: Pass, value_at: int, extra_at: int
               ) -> tuple[tuple[int, ...], np.ndarray, np.ndarray]:
        k = len(p.factor)
        if p.kind == SPARSE:
            blocks = p.factor.reshape(S, S // VECTOR_LANES, VECTOR_LANES)
            l, b = np.nonzero(np.any(blocks != 0, axis=2))
            order = np.lexsort((l, b))  # by output register, rows ascending
            l, b = l[order], b[order]
            starts = np.searchsorted(b, np.arange(S // VECTOR_LANES + 1))
            return ((BLOCK_SPARSE, extra_at, value_at), np.concatenate([starts, l]),
                    blocks[l, b].ravel())
        if p.inner % VECTOR_LANES == 0:
            return (16 * k + VECTOR_LANES, p.inner, value_at), none, p.factor.ravel()
        return (16 * k + p.inner, p.inner, value_at), none, _xor_table(p).ravel()

    return _table(plans, np.concatenate([columns, likelihoods]), num_observations,
                  VECTOR_FIELDS, encode)


@numba.njit(cache=True, nogil=True)
def vector_one(belief, a, z, ints, floats, out):  # pragma: no cover (compiled)
    """Eq. 6 for one belief into ``out`` with the vector kernel's table, ``ints`` and
    ``floats`` given by their addresses (``array.ctypes.data``; the caller keeps the arrays
    alive: an address passes in a tenth of the time an array takes): the observation's
    probability (0 or not finite where the update failed), or -2 for an index out of range,
    an array of the wrong shape or strides, or a belief that is no distribution."""
    A, Z, S = peek(ints, _0), peek(ints, _1), peek(ints, _2)
    if (a < 0 or a >= A or z < 0 or z >= Z or belief.shape[0] != S or out.shape[0] != S
            or belief.strides[0] != 8 or out.strides[0] != 8):
        return -2.0
    if not vector_check(belief, _0, S, BELIEF_TOLERANCE):
        return -2.0
    if S <= STACK_STATES:  # no allocation: a tenth of the update's time on the robot model
        return vector_update(belief, _0, np.uint64(a), np.uint64(z), ints, floats, None, out, _0)
    return vector_update(belief, _0, np.uint64(a), np.uint64(z), ints, floats,
                         np.empty(2 * S + _8), out, _0)


@numba.njit(cache=True, nogil=True)
def _vector_rows(flat_in, actions, observations, ints, floats, flat_out, status, first, end
                 ):  # pragma: no cover (compiled)
    """Rows ``first..end`` of a batch (rows of ``S`` in ``flat_in``) into ``flat_out``;
    ``status[i]``: 0 done, 1 the observation failed (impossible or not finite), 2 the belief
    is no distribution, 4 its action or observation is out of range."""
    A, Z, S = ints[_0], ints[_1], ints[_2]
    work = np.empty(2 * S + _8)
    for i in range(first, end):
        a, z = actions[i], observations[i]
        if a < 0 or a >= A or z < 0 or z >= Z:
            status[i] = 4
            continue
        at = np.uint64(i) * S
        if not vector_check(flat_in, at, S, BELIEF_TOLERANCE):
            status[i] = 2
            continue
        total = vector_update(flat_in, at, np.uint64(a), np.uint64(z), ints, floats, work,
                              flat_out, at)
        status[i] = 0 if normalizable(total) else 1


def _vector_batch(beliefs, actions, observations, ints, floats, out, status, chunks
                  ):  # pragma: no cover (compiled)
    """Eq. 6 for a batch ``(B, S)`` (C-contiguous, as ``out``) with the vector kernel,
    ``status`` as :func:`_vector_rows` says; the rows go to the threads in ``chunks`` chunks."""
    B = beliefs.shape[0]
    flat_in, flat_out = beliefs.ravel(), out.ravel()
    for c in numba.prange(chunks):
        _vector_rows(flat_in, actions, observations, ints, floats, flat_out, status,
                     c * B // chunks, (c + 1) * B // chunks)


#: The vector batch compiled twice, as the others: spread over the cores, and serial.
vector_batch = numba.njit(cache=True, nogil=True, parallel=True)(_vector_batch)
vector_batch_serial = numba.njit(cache=True, nogil=True)(serial_twin(_vector_batch))
