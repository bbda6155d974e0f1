"""The exact belief update of the paper's eq. 6, for one belief and for a batch of beliefs.

``b'(s') = O(z|a,s') sum_s T(s'|s,a) b(s) / Pr(z | b, a)``: a product with ``T[a]`` (dense, or
CSR for sparse models), a product with the column ``O[a][:, z]``, a normalization. A batch is
grouped by action, so each group is one matrix product (BLAS, or a sparse product); a compiled
kernel then applies each row's observation column and normalizes it in one pass, writing the
rows back in place. An observation of probability zero (on the robot model, any monitor
outside FP) shows as a zero sum, and only then does the slow, explaining path run.

Transitions of independent groups of components are Kronecker products, ``T[a] = kron(F, G)``
(on the robot model every action's but NP's, 8 x 8 times 16 x 16): then a batch's product is
two small ones, ``S (m + n)`` multiply-adds per belief instead of ``S**2``
(:func:`kronecker_factors` finds them in the flat matrix, exactly, for any model).
"""

from __future__ import annotations

import warnings
from typing import Literal

import numba
import numpy as np
import scipy.sparse as sp

from vigia.errors import ImpossibleObservationError, VigiaError
from vigia.model import POMDP

OnImpossible = Literal["raise", "predict"]


class ImpossibleObservationWarning(UserWarning):
    """An observation of probability zero met with ``on_impossible="predict"``: the belief was
    replaced by the prediction ``b T[a]``, ignoring the observation."""


def describe_belief(model: POMDP, belief: np.ndarray, top: int = 3) -> str:
    """The ``top`` most likely states with their probabilities, e.g. ``RT_PP 0.62, PP 0.30``."""
    order = np.argsort(-belief, kind="stable")[:top]
    return ", ".join(f"{model.states[s]} {belief[s]:.3g}" for s in order if belief[s] > 0)


def as_beliefs(beliefs: np.ndarray, num_states: int, ndim: int) -> np.ndarray:
    """``beliefs`` as a float64 array of shape ``(S,)`` (``ndim`` 1) or ``(B, S)`` (2), or a
    :class:`~vigia.errors.VigiaError` saying what shape came instead."""
    beliefs = np.asarray(beliefs, dtype=np.float64)
    if beliefs.ndim != ndim or beliefs.shape[-1] != num_states:
        want = "(S,)" if ndim == 1 else "(B, S)"
        raise VigiaError(f"belief has shape {beliefs.shape}, expected {want} with S={num_states}")
    return beliefs


def kronecker_factors(T: np.ndarray, tol: float = 1e-13) -> tuple[np.ndarray, np.ndarray] | None:
    """``(F, G)`` with ``kron(F, G) == T`` within ``tol`` entrywise, ``F`` as small as the
    fewest multiply-adds allow, or None where ``T`` is no such product.

    ``T[i*n + k, j*n + l] = F[i, j] G[k, l]``: rearranged as ``R[(i, j), (k, l)]`` it is the
    rank-one ``vec(F) vec(G)^T``, read off the row and column of its largest entry.
    """
    S = T.shape[0]
    sizes = sorted((m for m in range(2, S) if S % m == 0), key=lambda m: (m + S // m, m))
    for m in sizes:
        n = S // m
        R = T.reshape(m, n, m, n).transpose(0, 2, 1, 3).reshape(m * m, n * n)
        i, j = np.unravel_index(np.argmax(R), R.shape)
        F = (R[:, j] / R[i, j]).reshape(m, m)
        G = R[i].reshape(n, n)
        if np.abs(np.kron(F, G) - T).max() <= tol:
            return F, G
    return None


@numba.njit(cache=True, nogil=True)
def _observe_and_normalize(predicted, columns, column_of, rows, out, failed):
    """``out[rows[k]] = predicted[k] * columns[column_of[k]]``, normalized; ``failed[rows[k]]``
    where that has no positive, finite sum (the row is then left untouched)."""
    S = predicted.shape[1]
    for k in range(predicted.shape[0]):
        column = columns[column_of[k]]
        total = 0.0
        for s in range(S):
            total += predicted[k, s] * column[s]
        i = rows[k]
        if total > 0.0 and total < np.inf:
            scale = 1.0 / total
            for s in range(S):
                out[i, s] = predicted[k, s] * column[s] * scale
        else:
            failed[i] = True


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
        # (F^T, G) where T[a] = kron(F, G) saves at least three quarters of a batch's work.
        self._factors: list[tuple[np.ndarray, np.ndarray] | None] = []
        for a in range(model.num_actions):
            found = None if self._sparse else kronecker_factors(model.dense_T(a))
            if found is not None and 4 * sum(f.shape[0] for f in found) > self.num_states:
                found = None
            self._factors.append(None if found is None else
                                 (np.ascontiguousarray(found[0].T), found[1]))
        self._scratch = [np.empty(0), np.empty(0)]
        #: Row ``a * Z + z`` is the column ``O[a][:, z]``.
        self._columns = np.ascontiguousarray(
            np.concatenate([model.dense_O(a).T for a in range(model.num_actions)]))

    # -- indices ---------------------------------------------------------------------------

    def _action(self, action: int | str) -> int:
        if isinstance(action, str):
            return self.model.action_index(action)
        a = int(action)
        if not 0 <= a < self.model.num_actions:
            raise VigiaError(f"action index {a} is outside 0..{self.model.num_actions - 1}")
        return a

    def _observation(self, observation: int | str) -> int:
        if isinstance(observation, str):
            return self.model.observation_index(observation)
        z = int(observation)
        if not 0 <= z < self.num_observations:
            raise VigiaError(
                f"observation index {z} is outside 0..{self.num_observations - 1}"
            )
        return z

    def _beliefs(self, beliefs: np.ndarray, ndim: int) -> np.ndarray:
        return as_beliefs(beliefs, self.num_states, ndim)

    # -- one belief ------------------------------------------------------------------------

    def predict(self, belief: np.ndarray, action: int | str) -> np.ndarray:
        """``b T[a]``: the distribution of the next state before the observation."""
        return self._predict_one(self._beliefs(belief, 1), self._action(action))

    def _predict_one(self, belief: np.ndarray, a: int) -> np.ndarray:
        factors = self._factors[a]
        if factors is not None:  # kron(F, G): two small products beat one large
            Ft, G = factors
            return (Ft @ (belief.reshape(Ft.shape[0], G.shape[0]) @ G)).ravel()
        return self._transition[a] @ belief if self._sparse else belief @ self._transition[a]

    def predict_batch(self, beliefs: np.ndarray, action: int | str,
                      out: np.ndarray | None = None) -> np.ndarray:
        """``beliefs T[a]`` for beliefs ``(B, S)`` and one action: the predicted beliefs, into
        ``out`` (a float64 ``(B, S)`` array) where given, as numpy does."""
        return self._predict_rows(self._beliefs(beliefs, 2), self._action(action), out)

    def _predict_rows(self, beliefs: np.ndarray, a: int, out: np.ndarray | None = None
                      ) -> np.ndarray:
        """``beliefs T[a]``, into ``out`` where given."""
        factors = self._factors[a]
        if factors is not None:
            # beliefs @ kron(F, G) as (B, m, n): G on the last axis, then F on the middle one.
            Ft, G = factors
            B, m, n = beliefs.shape[0], Ft.shape[0], G.shape[0]
            inner = np.matmul(beliefs.reshape(B, m, n), G,
                              out=self._work(0, B * m * n).reshape(B, m, n))
            out = np.empty(beliefs.shape) if out is None else out
            np.matmul(Ft, inner, out=out.reshape(B, m, n))
            return out
        if self._sparse:
            predicted = (self._transition[a] @ beliefs.T).T
            if out is None:
                return np.ascontiguousarray(predicted)
            out[...] = predicted
            return out
        return np.matmul(beliefs, self._transition[a], out=out)

    def _work(self, slot: int, size: int) -> np.ndarray:
        """A flat work array of ``size`` entries, kept between calls: a product written into
        memory already in use skips the cost of fresh pages (measured 1.5 to 2 times faster
        at batch 4096)."""
        if self._scratch[slot].size < size:
            self._scratch[slot] = np.empty(size)
        return self._scratch[slot][:size]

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
        u = self._predict_one(belief, a)
        u *= self._columns[a * self.num_observations + z]
        total = u.sum()
        if 0.0 < total < np.inf:
            u /= total
            return u, None
        if not np.isfinite(total):
            raise VigiaError("belief has non-finite entries: " + repr(belief[:8]))
        return self._predict_one(belief, a), self._why_impossible(belief, a, z)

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

    def update_batch(self, beliefs: np.ndarray, actions: np.ndarray, observations: np.ndarray
                     ) -> np.ndarray:
        """Posterior beliefs ``(B, S)`` for beliefs ``(B, S)``, actions ``(B,)`` and
        observations ``(B,)`` (indices); row ``i`` equals ``update(beliefs[i], ...)``."""
        beliefs = self._beliefs(beliefs, 2)
        actions = np.asarray(actions, dtype=np.int64)
        observations = np.asarray(observations, dtype=np.int64)
        B = beliefs.shape[0]
        if actions.shape != (B,) or observations.shape != (B,):
            raise VigiaError(f"{B} beliefs need {B} actions and {B} observations, got "
                             f"shapes {actions.shape} and {observations.shape}")
        A, Z = self.model.num_actions, self.num_observations
        if B and (actions.min() < 0 or actions.max() >= A or observations.min() < 0
                  or observations.max() >= Z):
            raise VigiaError(f"actions must lie in 0..{A - 1} and observations in 0..{Z - 1}")
        out = np.empty((B, self.num_states))
        failed = np.zeros(B, dtype=bool)
        order = np.argsort(actions, kind="stable")
        bounds = np.r_[0, np.cumsum(np.bincount(actions, minlength=A))]
        for a in np.flatnonzero(np.diff(bounds)):
            rows = order[bounds[a]:bounds[a + 1]]
            work = self._work(1, rows.size * self.num_states).reshape(rows.size, -1)
            predicted = self._predict_rows(beliefs if rows.size == B else beliefs[rows], a,
                                           out=work)
            _observe_and_normalize(predicted, self._columns, a * Z + observations[rows], rows,
                                   out, failed)
        for i in np.flatnonzero(failed):
            if not np.all(np.isfinite(beliefs[i])):
                raise VigiaError(f"belief {i} of the batch has non-finite entries")
            a, z = int(actions[i]), int(observations[i])
            self._impossible(self._why_impossible(beliefs[i], a, z, i))
            out[i] = self._predict_one(beliefs[i], a)
        return out
