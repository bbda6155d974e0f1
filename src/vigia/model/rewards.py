"""Rewards as Cassandra's format states them (``R(a, s, s', z)`` entries with wildcards), and the
expected immediate rewards ``R(a, s)`` they give."""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

#: An entry's index that matches every index.
WILDCARD = -1


@dataclass(frozen=True, eq=False)
class RewardRules:
    """Rewards ``R(a, s, s', z)`` as Cassandra's format states them.

    Entries in file order; ``WILDCARD`` (-1) in a position matches every index; where several
    entries match, the last one wins; where none does, the reward is 0. Values are rewards (a
    ``values: cost`` file is negated on reading).
    """

    action: np.ndarray
    state: np.ndarray
    next_state: np.ndarray
    observation: np.ndarray
    value: np.ndarray

    @staticmethod
    def from_rows(rows: list[tuple[int, int, int, int, float]]) -> RewardRules:
        table = np.array(rows, dtype=np.float64).reshape(-1, 5)
        idx = table[:, :4].astype(np.int64)
        return RewardRules(idx[:, 0], idx[:, 1], idx[:, 2], idx[:, 3], table[:, 4].copy())

    def __len__(self) -> int:
        return int(self.value.shape[0])

    def rows(self) -> list[tuple[int, int, int, int, float]]:
        return [
            (int(a), int(s), int(s2), int(z), float(v))
            for a, s, s2, z, v in zip(
                self.action, self.state, self.next_state, self.observation, self.value,
                strict=True,
            )
        ]

    def same_as(self, other: RewardRules) -> bool:
        return all(
            np.array_equal(getattr(self, f), getattr(other, f))
            for f in ("action", "state", "next_state", "observation", "value")
        )


def expected_rewards(rules: RewardRules, T: Sequence[np.ndarray | sp.csr_array],
                     O: Sequence[np.ndarray | sp.csr_array], num_states: int) -> np.ndarray:
    """``R[a, s] = sum_{s', z} T(s'|s,a) O(z|a,s') R(a,s,s',z)`` with last-entry-wins semantics.

    Entries that do not depend on ``s'`` or ``z`` are resolved in bulk. For a state that also has
    entries naming ``s'`` or ``z`` after its last such bulk entry, those entries are walked from
    the last one back, each adding its value on the part of the (s', z) mass that no later entry
    covers; so the cost follows the number of entries, not ``S * S * Z``.
    """
    S, A = num_states, len(T)
    R = np.zeros((A, S))
    for a in range(A):
        pos = np.flatnonzero((rules.action == a) | (rules.action == WILDCARD))
        if pos.size == 0:
            continue
        st, nxt, obs, val = (rules.state[pos], rules.next_state[pos],
                             rules.observation[pos], rules.value[pos])
        flat = (nxt == WILDCARD) & (obs == WILDCARD)
        # Position (in ``pos``) of the last flat entry matching each state, -1 if none.
        last = np.full(S, -1, dtype=np.int64)
        k = np.arange(pos.size)
        specific = flat & (st != WILDCARD)
        np.maximum.at(last, st[specific], k[specific])
        wild = np.flatnonzero(flat & (st == WILDCARD))
        if wild.size:
            last = np.maximum(last, wild[-1])
        base = np.where(last >= 0, val[np.maximum(last, 0)], 0.0)
        Ta = T[a]
        Oa = O[a].toarray() if sp.issparse(O[a]) else O[a]
        o_mass = Oa.sum(axis=1)
        R[a] = base * np.asarray(Ta @ o_mass).ravel()
        detail = np.flatnonzero(~flat)
        if detail.size == 0:
            continue
        per_state: dict[int, list[int]] = defaultdict(list)
        for j in detail[st[detail] != WILDCARD].tolist():
            per_state[int(st[j])].append(j)
        wild_detail = detail[st[detail] == WILDCARD].tolist()
        touched = set(per_state)
        if wild_detail:
            touched.update(np.flatnonzero(last < wild_detail[-1]).tolist())
        for s in touched:
            after = sorted([j for j in wild_detail if j > last[s]]
                           + [j for j in per_state.get(s, ()) if j > last[s]])
            if after:
                idx, prob = _row(Ta, s)
                R[a, s] += _overrides(after[::-1], nxt, obs, val, float(base[s]), idx, prob,
                                      Oa, o_mass)
    return R


def _row(T: np.ndarray | sp.csr_array, s: int) -> tuple[np.ndarray, np.ndarray]:
    """The next states ``T[s]`` reaches and their probabilities."""
    if sp.issparse(T):
        lo, hi = T.indptr[s], T.indptr[s + 1]
        return T.indices[lo:hi], T.data[lo:hi]
    idx = np.flatnonzero(T[s])
    return idx, T[s, idx]


def _overrides(latest_first: list[int], nxt: np.ndarray, obs: np.ndarray, val: np.ndarray,
               base: float, idx: np.ndarray, prob: np.ndarray, O: np.ndarray,
               o_mass: np.ndarray) -> float:
    """``sum_j (v_j - base) * m_j``: ``m_j`` the (s', z) mass of entry ``j`` that no later entry
    covers (entries given latest first), for one state whose next states are ``idx``."""
    t: Callable[[int, float], float] = dict(zip(idx.tolist(), prob.tolist(), strict=True)).get
    rows: set[int] = set()       # s' whose every z is covered
    cols: set[int] = set()       # z covered for every s'
    cells: set[tuple[int, int]] = set()
    total = 0.0
    for j in latest_first:
        s2, z, v = int(nxt[j]), int(obs[j]), float(val[j])
        if s2 != WILDCARD and z != WILDCARD:
            if s2 in rows or z in cols or (s2, z) in cells:
                continue
            cells.add((s2, z))
            mass = t(s2, 0.0) * O[s2, z]
        elif s2 != WILDCARD:
            if s2 in rows:
                continue
            covered = sum(O[s2, c] for c in cols) + sum(
                O[r, c] for r, c in cells if r == s2 and c not in cols)
            rows.add(s2)
            mass = t(s2, 0.0) * (o_mass[s2] - covered)
        else:
            if z in cols:
                continue
            covered = sum(t(r, 0.0) * O[r, z] for r in rows) + sum(
                t(r, 0.0) * O[r, c] for r, c in cells if c == z and r not in rows)
            cols.add(z)
            mass = float(prob @ O[idx, z]) - covered
        total += (v - base) * mass
    return total
