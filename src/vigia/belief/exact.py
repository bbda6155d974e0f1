"""The exact belief update of the paper's eq. 6, for one belief and for a batch of beliefs.

``b'(s') = O(z|a,s') sum_s T(s'|s,a) b(s) / Pr(z | b, a)``: a product with ``T[a]``, a product
with the column ``O[a][:, z]``, a normalization. Where ``T[a]`` is a Kronecker product of small
factors (independent components: on the robot model every action's but NP's, FP's as
2 x 4 x 4 x 2 x 2), or sparse, the product runs as passes of a compiled kernel
(:mod:`vigia.belief.kernel`): ``b T[a]``, the observation and the normalization in one call,
one belief or a batch spread over the cores; in a batch the last pass of each action's group
is one BLAS product. Other transitions (dense without factors, or a sparse model's CSR) are
BLAS or sparse products, then the same kernel observes and normalizes. An observation of
probability zero (on the robot model, any monitor outside FP) shows as a zero sum, and only
then does the slow, explaining path run.
"""

from __future__ import annotations

import warnings
from typing import Literal

import numba
import numpy as np
import scipy.sparse as sp

from vigia.belief.kernel import (
    BELIEF_TOLERANCE,
    LAST,
    MIN_NORMALIZER,
    PARALLEL_GROUP,
    VECTOR_LANES,
    entry_point,
    group_by_action,
    kronecker_chain,
    kronecker_factors,
    pack,
    pack_vector,
    plan,
    slp_vectorized,
    tile_batch,
    tile_plan,
    update_group,
    update_group_serial,
    update_one,
    update_tiles,
    update_tiles_serial,
    vector_batch,
    vector_batch_serial,
    vector_one,
    vector_plan,
)
from vigia.errors import ImpossibleObservationError, VigiaError
from vigia.model import POMDP

try:  # the C vector kernel, built at install where a C compiler is (setup.py)
    import vigia.belief._native as _native
except ImportError:  # pragma: no cover (an install without a C compiler)
    _native = None

#: Whether the C vector kernel runs here (built, and the CPU has FMA and AVX-512 or AVX2);
#: where not, the numba vector kernel runs the same tables.
NATIVE: bool = _native is not None and bool(_native.available())
#: The instruction set the C kernel runs on here ("avx512" or "avx2"; "" where not NATIVE).
NATIVE_ISA: str = _native.ISA if NATIVE else ""

__all__ = ["BeliefUpdater", "ImpossibleObservationWarning", "OnImpossible", "as_beliefs",
           "describe_belief", "kronecker_factors"]

_FLOAT = np.dtype(np.float64)

OnImpossible = Literal["raise", "predict"]
#: The kernels an updater can run on (see :meth:`BeliefUpdater._use_kernel`).
Kernel = Literal["native", "vector", "tile"]


class ImpossibleObservationWarning(UserWarning):
    """An observation of probability zero met with ``on_impossible="predict"``: the belief was
    replaced by the prediction ``b T[a]``, ignoring the observation."""


def describe_belief(model: POMDP, belief: np.ndarray, top: int = 3) -> str:
    """The ``top`` most likely states with their probabilities, e.g. ``RT_PP 0.62, PP 0.30``."""
    order = np.argsort(-belief, kind="stable")[:top]
    return ", ".join(f"{model.states[s]} {belief[s]:.3g}" for s in order if belief[s] > 0)


def _as_array(beliefs: np.ndarray, num_states: int, ndim: int) -> np.ndarray:
    """``beliefs`` as a float64 array of shape ``(S,)`` or ``(B, S)``, not yet checked to be
    distributions (the tile kernel checks those itself)."""
    try:
        beliefs = np.asarray(beliefs, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise VigiaError(f"a belief must be an array of numbers: {error}") from None
    if beliefs.ndim != ndim or beliefs.shape[-1] != num_states:
        want = "(S,)" if ndim == 1 else "(B, S)"
        raise VigiaError(f"belief has shape {beliefs.shape}, expected {want} with S={num_states}")
    return beliefs


def as_beliefs(beliefs: np.ndarray, num_states: int, ndim: int) -> np.ndarray:
    """``beliefs`` as a float64 array of shape ``(S,)`` (``ndim`` 1) or ``(B, S)`` (2), each a
    distribution (entries finite and non-negative, summing to 1 within
    :data:`BELIEF_TOLERANCE`), or a :class:`~vigia.errors.VigiaError` saying what came instead."""
    beliefs = _as_array(beliefs, num_states, ndim)
    sums = beliefs.sum(axis=-1)
    bad = ~(np.abs(sums - 1.0) <= BELIEF_TOLERANCE)  # nan and inf too
    negative = beliefs.min(axis=-1) < 0 if beliefs.size else np.zeros(sums.shape, bool)
    if np.any(bad) or np.any(negative):
        row = int(np.flatnonzero(np.ravel(bad | negative))[0])
        which = "the belief" if ndim == 1 else f"belief {row} of the batch"
        values = beliefs if ndim == 1 else beliefs[row]
        total = float(np.ravel(sums)[row])
        problem = ("has non-finite entries" if not np.isfinite(total) else
                   "has a negative entry" if np.ravel(negative)[row] else f"sums to {total:.9g}")
        raise VigiaError(f"{which} {problem}: {values[:8]!r}{' ...' if num_states > 8 else ''}; "
                         f"a belief is a distribution over the {num_states} states (entries "
                         f">= 0 summing to 1 within {BELIEF_TOLERANCE:g})")
    return beliefs


def _integer(value: object, kind: str) -> int:
    """An index passed in: an integer, or a float that is one (2.0); never a float cut to one
    (1.7 is no action)."""
    return int(_indices(np.asarray(value), kind))


def _indices(values: object, kind: str) -> np.ndarray:
    """Indices passed in as an array: integers, or floats that are whole numbers."""
    array = np.asarray(values)
    if array.dtype.kind == "f" and np.all(np.isfinite(array)) and np.all(
            array == np.round(array)) and np.all(np.abs(array) < 2**62):
        return array.astype(np.int64)
    if array.dtype.kind not in "iub":
        shown = array.ravel()[:4].tolist() if array.size else array
        raise VigiaError(f"{kind} must be integer indices, got {shown!r}")
    return array.astype(np.int64, copy=False)


class BeliefUpdater:
    """Exact Bayesian belief updates (eq. 6) for a tabular :class:`~vigia.model.POMDP`.

    ``on_impossible`` says what an observation of probability zero under the belief does:
    ``"raise"`` raises :class:`~vigia.errors.ImpossibleObservationError` naming the belief, the
    action and the observation; ``"predict"`` returns the predicted belief ``b T[a]`` and warns
    with :class:`ImpossibleObservationWarning`. Actions and observations are indices or names.
    Beliefs are float64 arrays of shape ``(S,)`` (or ``(B, S)``) that sum to 1. An updater
    keeps work arrays between calls: give each thread its own.
    """

    def __init__(self, model: POMDP, *, on_impossible: OnImpossible = "raise") -> None:
        if on_impossible not in ("raise", "predict"):
            raise VigiaError(
                f"on_impossible must be 'raise' or 'predict', not {on_impossible!r}"
            )
        self.model = model
        self.on_impossible: OnImpossible = on_impossible
        self.num_states = model.num_states
        self.num_observations = model.num_observations
        # Sparse models multiply from the left by the transpose, which CSR does fastest.
        self._sparse = model.is_sparse
        self._transition = [
            sp.csr_array(sp.csr_array(t).T) if self._sparse else model.dense_T(a)
            for a, t in enumerate(model.T)
        ]
        chains = [None if self._sparse else kronecker_chain(model.dense_T(a))
                  for a in range(model.num_actions)]
        #: Per action, the kernel's passes (None: a BLAS or sparse product instead).
        self.plans = [None if chain is None else plan(model.dense_T(a), chain)
                      for a, chain in enumerate(chains)]
        #: Per action, the tile kernel's passes (batches use it where no action has None).
        self.tile_plans = [None if chain is None else tile_plan(model.dense_T(a), chain)
                           for a, chain in enumerate(chains)]
        #: Row ``a * Z + z`` is the column ``O[a][:, z]``.
        columns = np.ascontiguousarray(
            np.concatenate([model.dense_O(a).T for a in range(model.num_actions)]))
        self._ints, self._floats = pack(self.plans, columns, self.num_observations)
        self._tiles = None if None in self.tile_plans else pack(
            self.tile_plans, columns, self.num_observations)
        #: Per action, the vector kernel's passes (dense models of a multiple of 8 states
        #: whose transitions factor or are sparse): single updates and batches use it where
        #: there are.
        vector = None if self._sparse or self.num_states % VECTOR_LANES else [
            vector_plan(model.dense_T(a), chain) for a, chain in enumerate(chains)]
        self.vector_plans = None if vector is None or None in vector else vector
        self._packed_vector = None if self.vector_plans is None else pack_vector(
            self.vector_plans, columns, np.concatenate(
                [(model.dense_T(a) @ model.dense_O(a)).T for a in range(model.num_actions)]),
            self.num_observations)
        self._scratch = np.empty(0)
        self._use_kernel("native" if NATIVE else "vector")

    def _use_kernel(self, kernel: Kernel) -> None:
        """Run on ``kernel`` where the model has the vector kernel's tables, else on the tile
        kernel: ``"native"``, the C vector kernel (the default where :data:`NATIVE`);
        ``"vector"``, the numba one (the default elsewhere); ``"tile"``, the kernels before
        them (the tile kernel for batches, ``update_one`` for single updates).
        benchmarks/bench_belief.py compares the three."""
        if kernel == "native" and not NATIVE:
            raise VigiaError("the C belief kernel is not available here (vigia.belief._native "
                             "was not built, or the CPU lacks FMA with AVX2 or AVX-512): use "
                             "'vector'")
        self._vector = self._packed_vector if kernel != "tile" else None
        self._native = kernel == "native" and self._vector is not None
        S = self.num_states
        if self._vector is None:
            tables = self._ints, self._floats
            with slp_vectorized():  # compiled (or read from the cache) with SLP on, once
                single = entry_point(update_one, np.full(S, 1.0 / S), 0, 0, *tables,
                                     np.empty(S))
        elif self._native:
            tables, single = self._vector, _native.update_one
        else:  # the tables by their addresses (self._vector keeps them)
            tables = tuple(int(t.ctypes.data) for t in self._vector)
            single = entry_point(vector_one, np.full(S, 1.0 / S), 0, 0, *tables, np.empty(S))
        #: The single update's compiled call and its tables (see :meth:`update`).
        self._single, (self._single_ints, self._single_floats) = single, tables
        #: The fast path of :meth:`update`: ``(belief, a, z, ints, floats)`` to the posterior,
        #: or None for the checked way.
        self._posterior = _native.posterior if self._native else self._compiled_posterior

    def _compiled_posterior(self, belief: object, action: object, observation: object,
                            ints: object, floats: object) -> np.ndarray | None:
        """:meth:`update`'s fast path on the numba kernels (as ``_native.posterior``)."""
        if (type(belief) is np.ndarray and belief.ndim == 1 and belief.dtype is _FLOAT
                and type(action) is int and type(observation) is int):
            out = np.empty(self.num_states)
            try:
                total = self._single(belief, action, observation, ints, floats, out)
            except OverflowError:  # an index past int64: the checked way words it
                return None
            if MIN_NORMALIZER < total < np.inf:
                return out
        return None

    # -- indices ---------------------------------------------------------------------------

    def _action(self, action: int | str) -> int:
        if isinstance(action, str):
            return self.model.action_index(action)
        a = _integer(action, "action")
        if not 0 <= a < self.model.num_actions:
            raise VigiaError(f"action index {a} is outside 0..{self.model.num_actions - 1}")
        return a

    def _observation(self, observation: int | str) -> int:
        if isinstance(observation, str):
            return self.model.observation_index(observation)
        z = _integer(observation, "observation")
        if not 0 <= z < self.num_observations:
            raise VigiaError(
                f"observation index {z} is outside 0..{self.num_observations - 1}"
            )
        return z

    def _beliefs(self, beliefs: np.ndarray, ndim: int) -> np.ndarray:
        return np.ascontiguousarray(as_beliefs(beliefs, self.num_states, ndim))

    # -- one belief ------------------------------------------------------------------------

    def predict(self, belief: np.ndarray, action: int | str) -> np.ndarray:
        """``b T[a]``: the distribution of the next state before the observation."""
        return self.predict_batch(self._beliefs(belief, 1)[None], action)[0]

    def observation_probabilities(self, belief: np.ndarray, action: int | str) -> np.ndarray:
        """``Pr(z | b, a)`` for every observation, shape ``(Z,)``."""
        a = self._action(action)
        predicted = self.predict(belief, a)
        O = self.model.O[a]
        return np.asarray(O.T @ predicted) if sp.issparse(O) else predicted @ O

    def update(self, belief: np.ndarray, action: int | str, observation: int | str
               ) -> np.ndarray:
        """The posterior belief after doing ``action`` in ``belief`` and observing
        ``observation`` (eq. 6); a new array."""
        # The fast path: a float64 vector and int indices straight to the compiled kernel,
        # which checks the types, ranges, shape, strides and that the belief is a
        # distribution itself; None: the checked way below, which words what was wrong.
        posterior = self._posterior(belief, action, observation, self._single_ints,
                                    self._single_floats)
        if posterior is not None:
            return posterior
        posterior, impossible = self.update_or_predict(belief, action, observation)
        if impossible is not None:
            self._impossible(impossible)
        return posterior

    def update_or_predict(self, belief: np.ndarray, action: int | str,
                          observation: int | str) -> tuple[np.ndarray, str | None]:
        """The posterior (eq. 6) and ``None``; or, where the observation has probability 0
        under the belief, the predicted belief ``b T[a]`` and why, whatever ``on_impossible``
        says. The supervisor's step reports the why; nothing is raised or warned."""
        a, z = self._action(action), self._observation(observation)
        belief = self._beliefs(belief, 1)
        out = np.empty(self.num_states)
        total = self._one(belief, a, z, out)
        if total == -1.0:  # no passes for a: a BLAS or sparse product first
            row = np.zeros(1, dtype=np.int64)
            status = self._group(belief[None], row, a, np.array([z]), out[None], row)
            total = 1.0 if status[0] == 0 else 0.0
        if MIN_NORMALIZER < total < np.inf:
            return out, None
        if not np.all(np.isfinite(belief)):
            raise VigiaError("belief has non-finite entries: " + repr(belief[:8]))
        posterior = self._careful(belief, a, z)
        if posterior is not None:
            return posterior, None
        return self.predict(belief, a), self._why_impossible(belief, a, z)

    def _careful(self, belief: np.ndarray, a: int, z: int) -> np.ndarray | None:
        """Eq. 6 by plain numpy, dividing by the observation's probability: the way of a belief
        whose probability the kernels do not divide out (at most MIN_NORMALIZER, 2 ** -1000:
        the reciprocal they multiply by could overflow); None where it is 0."""
        O = self.model.O[a]
        column = O[:, [z]].toarray().ravel() if sp.issparse(O) else O[:, z]
        x = self.predict(belief, a) * column
        total = x.sum()
        return x / total if 0.0 < total < np.inf else None

    def _one(self, belief: np.ndarray, a: int, z: int, out: np.ndarray) -> float:
        """One belief's update into ``out`` by the kernel for this model: the observation's
        probability, -1 where ``a`` has no passes, -2 for bad input (see :func:`update_one`)."""
        return self._single(belief, a, z, self._single_ints, self._single_floats, out)

    def _why_impossible(self, belief: np.ndarray, a: int, z: int, row: int | None = None
                        ) -> str:
        model = self.model
        which = "the belief" if row is None else f"belief {row} of the batch"
        return (f"observation {model.observations[z]!r} has probability 0 after action "
                f"{model.actions[a]!r} from {which} [{describe_belief(model, belief)}]")

    def _impossible(self, what: str) -> None:
        """Raise or warn, as ``on_impossible`` says, for the impossible observation ``what``."""
        if self.on_impossible == "raise":
            raise ImpossibleObservationError(
                f"{self.model.source}: {what}; the model says it cannot happen: check the "
                "observation source and the model's observation probabilities, or update with "
                "on_impossible='predict' to keep the predicted belief"
            )
        warnings.warn(f"{what}; keeping the predicted belief", ImpossibleObservationWarning,
                      stacklevel=3)

    # -- a batch ---------------------------------------------------------------------------

    def predict_batch(self, beliefs: np.ndarray, action: int | str,
                      out: np.ndarray | None = None) -> np.ndarray:
        """``beliefs T[a]`` for beliefs ``(B, S)`` and one action: the predicted beliefs, into
        ``out`` (a float64 ``(B, S)`` array) where given, as numpy does."""
        beliefs, a = self._beliefs(beliefs, 2), self._action(action)
        B = len(beliefs)
        out = np.empty(beliefs.shape) if out is None else out
        target = out if out.flags.c_contiguous and out.dtype == _FLOAT else np.empty(out.shape)
        rows = np.arange(B)
        self._group(beliefs, rows, a, np.zeros(B, dtype=np.int64), target, rows, observe=False)
        if target is not out:
            out[...] = target
        return out

    def _work(self, size: int) -> np.ndarray:
        """A flat work array of ``size`` entries, kept between calls: a product written into
        memory already in use skips the cost of fresh pages (measured 1.5 to 2 times faster
        at batch 4096)."""
        if self._scratch.size < size:
            self._scratch = np.empty(size)
        return self._scratch[:size]

    def _group(self, beliefs: np.ndarray, rows: np.ndarray, a: int, observations: np.ndarray,
               out: np.ndarray, out_rows: np.ndarray, observe: bool = True) -> np.ndarray:
        """``beliefs[rows]`` with action ``a`` and their observations into ``out[out_rows]``
        (``observe`` False: the predictions only); the status of each (0: done)."""
        passes = self.plans[a]
        n, S = len(rows), self.num_states
        status = np.empty(n, dtype=np.int64)
        if n == 0:
            return status
        source, source_rows, skip_last = beliefs, rows, False
        everyone = n == len(beliefs)
        if passes is None or (passes and passes[-1].kind == LAST):
            # A product of the whole group: the transition (BLAS, or CSR), or the last pass's
            # factor on the beliefs seen as (B, outer, k): numpy's stacked product (one BLAS
            # call on (B * outer, k) ran 4 times slower on the loaded 2-core machine, its
            # threads waiting on each other).
            chosen = beliefs if everyone else beliefs[rows]
            source, source_rows = self._work(n * S).reshape(n, S), np.arange(n)
            if passes:
                factor = passes[-1].factor
                k = len(factor)
                np.matmul(chosen.reshape(n, -1, k), factor, out=source.reshape(n, -1, k))
                skip_last = True
            elif self._sparse:
                source[...] = (self._transition[a] @ chosen.T).T
            else:
                np.matmul(chosen, self._transition[a], out=source)
        parallel = n >= PARALLEL_GROUP
        with slp_vectorized():
            (update_group if parallel else update_group_serial)(
                source, source_rows, a, observations, skip_last, observe, self._ints,
                self._floats, out, out_rows, status,
                min(n, 8 * numba.get_num_threads()) if parallel else 1)
        return status

    def update_batch(self, beliefs: np.ndarray, actions: np.ndarray, observations: np.ndarray
                     ) -> np.ndarray:
        """Posterior beliefs ``(B, S)`` for beliefs ``(B, S)``, actions ``(B,)`` and
        observations ``(B,)`` (indices); row ``i`` equals ``update(beliefs[i], ...)``."""
        # The tile and vector kernels check that the beliefs are distributions themselves.
        beliefs = (self._beliefs(beliefs, 2) if self._tiles is None and self._vector is None
                   else np.ascontiguousarray(_as_array(beliefs, self.num_states, 2)))
        actions = np.ascontiguousarray(_indices(actions, "actions"))
        observations = np.ascontiguousarray(_indices(observations, "observations"))
        B = beliefs.shape[0]
        if actions.shape != (B,) or observations.shape != (B,):
            raise VigiaError(f"{B} beliefs need {B} actions and {B} observations, got "
                             f"shapes {actions.shape} and {observations.shape}")
        A, Z = self.model.num_actions, self.num_observations
        out = np.empty((B, self.num_states))
        if self._vector is not None:
            failed = self._update_vector(beliefs, actions, observations, out)
        elif self._tiles is not None:
            failed = self._update_tiles(beliefs, actions, observations, out)
        else:
            order, bounds = group_by_action(actions, observations, A, Z)
            if bounds[0] < 0:
                raise VigiaError(f"actions must lie in 0..{A - 1} and observations in "
                                 f"0..{Z - 1}")
            failed = []
            for a in np.flatnonzero(np.diff(bounds)):
                rows = order[bounds[a]:bounds[a + 1]]
                status = self._group(beliefs, rows, int(a), observations[rows], out, rows)
                failed.extend(rows[status != 0])
        for i in sorted(failed):
            if not np.all(np.isfinite(beliefs[i])):
                raise VigiaError(f"belief {i} of the batch has non-finite entries")
            a, z = int(actions[i]), int(observations[i])
            posterior = self._careful(beliefs[i], a, z)
            if posterior is None:
                self._impossible(self._why_impossible(beliefs[i], a, z, i))
                posterior = self.predict(beliefs[i], a)
            out[i] = posterior
        return out

    def _update_vector(self, beliefs: np.ndarray, actions: np.ndarray,
                       observations: np.ndarray, out: np.ndarray) -> np.ndarray:
        """The batch through the vector kernel into ``out``; the rows that failed (impossible
        or not finite), for the caller to explain. The kernel checks the indices and that each
        belief is a distribution; the errors are worded here."""
        status = np.empty(len(beliefs), dtype=np.int64)
        threads = numba.get_num_threads() if len(beliefs) >= PARALLEL_GROUP else 1
        if self._native:
            _native.update_batch(beliefs, actions, observations, *self._vector, out, status,
                                 threads)
        elif threads > 1:
            vector_batch(beliefs, actions, observations, *self._vector, out, status,
                         min(len(beliefs), 8 * threads))
        else:
            vector_batch_serial(beliefs, actions, observations, *self._vector, out, status, 1)
        worst = int(status.max(initial=0))  # one pass: statuses are 0, 1, 2 and 4
        if worst >= 4:
            A, Z = self.model.num_actions, self.num_observations
            raise VigiaError(f"actions must lie in 0..{A - 1} and observations in 0..{Z - 1}")
        if worst >= 2:  # a belief that is no distribution: the typed error names it
            self._beliefs(beliefs, 2)
        return np.flatnonzero(status & 1) if worst else np.zeros(0, dtype=np.intp)

    def _update_tiles(self, beliefs: np.ndarray, actions: np.ndarray, observations: np.ndarray,
                      out: np.ndarray) -> np.ndarray:
        """The batch through the tile kernel into ``out``; the rows that failed (impossible
        or not finite), for the caller to explain. The kernel checks that the beliefs are
        distributions as :func:`as_beliefs` does, which then words the error."""
        A, Z = self.model.num_actions, self.num_observations
        ints, floats = self._tiles
        with slp_vectorized():
            order, tiles = tile_batch(actions, observations, A, Z)
            if len(order) and order[0] < 0:
                raise VigiaError(f"actions must lie in 0..{A - 1} and observations in "
                                 f"0..{Z - 1}")
            status = np.empty(len(beliefs), dtype=np.int64)
            if len(beliefs) >= PARALLEL_GROUP:
                update_tiles(beliefs, order, tiles, ints, floats, out, status,
                             min(len(tiles), 8 * numba.get_num_threads()))
            else:
                update_tiles_serial(beliefs, order, tiles, ints, floats, out, status, 1)
        if np.any(status >= 2):  # a belief that is no distribution: the typed error names it
            self._beliefs(beliefs, 2)
        return np.flatnonzero(status & 1)
