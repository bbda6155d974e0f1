"""The tabular (flat) POMDP that every part of vigia works on.

Conventions, the same everywhere in vigia: arguments in the order ``state, action, next_state,
observation``; ``T[a]`` is the ``(S, S)`` matrix of ``T(s' | s, a)`` (row ``s``, column ``s'``);
``O[a]`` is the ``(S, Z)`` matrix of ``O(z | a, s')`` (row ``s'``); ``R`` is the ``(A, S)`` array of
expected immediate rewards ``R(a, s) = sum_{s', z} T(s'|s,a) O(z|a,s') R(a, s, s', z)`` that solvers
use, derived from the exact reward entries kept in ``rewards``. Each ``T[a]`` and ``O[a]`` is a
dense ``numpy.ndarray`` or a ``scipy.sparse.csr_array``; :func:`choose_storage` picks one.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from typing import Literal

import numpy as np
import scipy.sparse as sp

from vigia.core.io import Budget
from vigia.errors import ModelError, UnknownNameError
from vigia.model.rewards import WILDCARD, RewardRules, expected_rewards

Matrix = np.ndarray | sp.csr_array
Storage = Literal["auto", "dense", "sparse"]

#: Rows must sum to 1 within this tolerance (pomdp-solve's); readers renormalize within it.
ROW_TOLERANCE = 1e-5
#: Above this many numbers per action, ``auto`` storage goes sparse when the matrix is sparse.
DENSE_LIMIT = 4_000_000


def default_memory_budget() -> int:
    """Half the machine's physical memory (or ``VIGIA_MEMORY_BUDGET``): the most a model may
    take unless told otherwise (see :class:`vigia.core.io.Budget`)."""
    return Budget.default().bytes


@dataclass(frozen=True)
class Parts:
    """The components behind a model's joint states and observations, as structure.

    ``state_components`` are the state components' labels in declaration order (a binary
    component's name, ``NAME-VALUE`` for each non-nominal value of a multi-valued one);
    ``states[s]`` the labels true in joint state ``s``; likewise ``observation_components`` and
    ``observations[z]``, the components fired in joint observation ``z``. A factored model's
    compile sets them; a plain file has none (see :mod:`vigia.model.joint`).
    """

    state_components: tuple[str, ...]
    states: tuple[frozenset[str], ...]
    observation_components: tuple[str, ...]
    observations: tuple[frozenset[str], ...]


@dataclass(frozen=True, eq=False)
class POMDP:
    """A flat POMDP: named states, actions and observations, start belief, T, O and rewards."""

    states: tuple[str, ...]
    actions: tuple[str, ...]
    observations: tuple[str, ...]
    discount: float
    start: np.ndarray
    T: tuple[Matrix, ...]
    O: tuple[Matrix, ...]
    rewards: RewardRules
    #: Where the model came from (a file path, ``"<robot>"``), for messages.
    source: str = "<model>"
    #: The components behind the joint names, where the model was compiled from a factored one.
    parts: Parts | None = field(default=None, compare=False, repr=False)
    _index: dict[str, dict[str, int]] = field(default_factory=dict, repr=False, compare=False)

    @property
    def num_states(self) -> int:
        return len(self.states)

    @property
    def num_actions(self) -> int:
        return len(self.actions)

    @property
    def num_observations(self) -> int:
        return len(self.observations)

    @property
    def is_sparse(self) -> bool:
        return any(sp.issparse(m) for m in (*self.T, *self.O))

    @cached_property
    def R(self) -> np.ndarray:
        """Expected immediate reward ``R[a, s]``, shape ``(A, S)``."""
        return expected_rewards(self.rewards, self.T, self.O, self.num_states)

    def _lookup(self, kind: str, names: tuple[str, ...], name: str) -> int:
        table = self._index.get(kind)
        if table is None:
            table = {n: i for i, n in enumerate(names)}
            self._index[kind] = table
        try:
            return table[name]
        except KeyError:
            raise UnknownNameError(kind, name, names) from None

    def state_index(self, name: str) -> int:
        return self._lookup("state", self.states, name)

    def action_index(self, name: str) -> int:
        return self._lookup("action", self.actions, name)

    def observation_index(self, name: str) -> int:
        return self._lookup("observation", self.observations, name)

    def dense_T(self, a: int) -> np.ndarray:
        m = self.T[a]
        return m.toarray() if sp.issparse(m) else m

    def dense_O(self, a: int) -> np.ndarray:
        m = self.O[a]
        return m.toarray() if sp.issparse(m) else m

    def with_storage(self, storage: Storage) -> POMDP:
        """The same model with T and O stored dense, sparse, or as :func:`choose_storage` picks."""
        return POMDP(
            self.states, self.actions, self.observations, self.discount, self.start,
            tuple(choose_storage(m, storage) for m in self.T),
            tuple(choose_storage(m, storage) for m in self.O),
            self.rewards, self.source, self.parts,
        )


def choose_storage(matrix: Matrix, storage: Storage = "auto") -> Matrix:
    """Store ``matrix`` dense or CSR; ``auto`` goes sparse when dense is large and mostly 0."""
    if storage == "dense":
        return matrix.toarray() if sp.issparse(matrix) else np.ascontiguousarray(matrix)
    if storage == "sparse":
        return sp.csr_array(matrix)
    size = matrix.shape[0] * matrix.shape[1]
    if size > DENSE_LIMIT and nonzeros(matrix) < 0.1 * size:
        return sp.csr_array(matrix)
    return matrix.toarray() if sp.issparse(matrix) else np.ascontiguousarray(matrix)


def nonzeros(m: Matrix) -> int:
    """How many entries of ``m`` are stored nonzero, dense or CSR."""
    return int(m.nnz) if sp.issparse(m) else int(np.count_nonzero(m))


def _row_sums(m: Matrix) -> np.ndarray:
    return np.asarray(m.sum(axis=1)).ravel()


def _min_entry(m: Matrix) -> float:
    data = m.data if sp.issparse(m) else m
    return float(data.min()) if data.size else 0.0


def consistency_problems(model: POMDP, tol: float = ROW_TOLERANCE) -> list[str]:
    """Every way ``model`` is not a well-formed POMDP, as readable lines (empty when it is)."""
    S, A, Z = model.num_states, model.num_actions, model.num_observations
    found: list[str] = []
    if not 0.0 <= model.discount <= 1.0:
        found.append(f"discount {model.discount} is outside [0, 1]")
    if len(model.T) != A or len(model.O) != A:
        found.append(f"{A} actions but {len(model.T)} transition and {len(model.O)} "
                     "observation matrices")
        return found
    if model.start.shape != (S,):
        found.append(f"start belief has shape {model.start.shape}, expected ({S},)")
    elif not np.all(np.isfinite(model.start)) or model.start.min() < 0:
        found.append("start belief has negative or non-finite entries")
    elif abs(model.start.sum() - 1.0) > tol:
        found.append(f"start belief sums to {model.start.sum():.9g}, expected 1")
    for a, name in enumerate(model.actions):
        for kind, m, shape, rows in (
            ("T", model.T[a], (S, S), model.states),
            ("O", model.O[a], (S, Z), model.states),
        ):
            if m.shape != shape:
                found.append(f"{kind}[{name}] has shape {m.shape}, expected {shape}")
                continue
            values = m.data if sp.issparse(m) else m
            if not np.all(np.isfinite(values)):
                found.append(f"{kind}[{name}] has non-finite entries")
                continue
            if _min_entry(m) < 0:
                found.append(f"{kind}[{name}] has negative entries")
            sums = _row_sums(m)
            bad = np.flatnonzero(np.abs(sums - 1.0) > tol)
            for i in bad[:5]:
                found.append(f"{kind}[{name}] row {rows[i]!r} sums to {sums[i]:.9g}, expected 1")
            if len(bad) > 5:
                found.append(f"{kind}[{name}]: {len(bad) - 5} more rows do not sum to 1")
    r = model.rewards
    for field_name, bound in (("action", A), ("state", S), ("next_state", S),
                              ("observation", Z)):
        col = getattr(r, field_name)
        if col.size and (col.min() < WILDCARD or col.max() >= bound):
            found.append(f"reward entries name a {field_name} index outside 0..{bound - 1}")
    if r.value.size and not np.all(np.isfinite(r.value)):
        found.append("reward entries have non-finite values")
    elif not found and not np.all(np.isfinite(model.R)):
        a, s = np.argwhere(~np.isfinite(model.R))[0]
        found.append(f"the expected reward of {model.actions[a]!r} in {model.states[s]!r} is "
                     f"{model.R[a, s]} (the rewards overflow: scale them down)")
    return found


def _same_matrix(m1: Matrix, m2: Matrix) -> bool:
    if sp.issparse(m1) != sp.issparse(m2) or m1.shape != m2.shape:
        return False
    if sp.issparse(m1):
        return all(np.array_equal(getattr(m1, k), getattr(m2, k))
                   for k in ("indptr", "indices", "data"))
    return np.array_equal(m1, m2)


def differences(a: POMDP, b: POMDP) -> list[str]:
    """Every way ``b`` is not exactly ``a`` (names, discount, start, T and O with their storage,
    reward rules), as readable lines; empty when they are the same model."""
    found = [f"{kind} differ" for kind in ("states", "actions", "observations")
             if getattr(a, kind) != getattr(b, kind)]
    if found:
        return found
    if a.discount != b.discount:
        found.append(f"discount {a.discount!r} != {b.discount!r}")
    if not np.array_equal(a.start, b.start):
        found.append("start beliefs differ")
    for kind in ("T", "O"):
        found += [f"{kind}[{name}] differs (numbers or storage)" for name, x, y in
                  zip(a.actions, getattr(a, kind), getattr(b, kind), strict=True)
                  if not _same_matrix(x, y)]
    if not a.rewards.same_as(b.rewards):
        found.append("reward rules differ")
    return found


def check_consistency(model: POMDP, tol: float = ROW_TOLERANCE) -> None:
    """Raise :class:`ModelError` listing every problem of ``model``; quiet when it is sound."""
    problems = consistency_problems(model, tol)
    if problems:
        raise ModelError(f"{model.source}: inconsistent model:\n  " + "\n  ".join(problems))
