"""Expected immediate rewards ``R(a, s)`` from Cassandra-style reward entries ``R(a, s, s', z)``."""

from __future__ import annotations

from collections import defaultdict
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

from vigia.model.pomdp import WILDCARD

if TYPE_CHECKING:
    from vigia.model.pomdp import POMDP


def expected_rewards(model: POMDP) -> np.ndarray:
    """``R[a, s] = sum_{s', z} T(s'|s,a) O(z|a,s') R(a,s,s',z)`` with last-entry-wins semantics.

    Entries that do not depend on ``s'`` or ``z`` are resolved in bulk; the others are applied per
    group of states that share the same entries, so the cost stays proportional to what the file
    states, not to ``S * S * Z``.
    """
    rules = model.rewards
    S, A, Z = model.num_states, model.num_actions, model.num_observations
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
        R[a] = base
        detail = np.flatnonzero(~flat)
        if detail.size == 0:
            continue
        # Group states by (last flat entry, detailed entries that come after it).
        groups: dict[tuple[int, tuple[int, ...]], list[int]] = defaultdict(list)
        wild_detail = detail[st[detail] == WILDCARD]
        per_state: dict[int, list[int]] = defaultdict(list)
        for j in detail[st[detail] != WILDCARD]:
            per_state[int(st[j])].append(int(j))
        touched = set(per_state)
        if wild_detail.size:
            candidates = np.flatnonzero(last < wild_detail[-1]).tolist()
            touched.update(candidates)
        for s in touched:
            after = sorted(
                [int(j) for j in wild_detail if j > last[s]]
                + [j for j in per_state.get(s, ()) if j > last[s]]
            )
            if after:
                groups[(int(last[s]), tuple(after))].append(s)
        Oa = model.O[a].toarray() if sp.issparse(model.O[a]) else model.O[a]
        for (_, after), states in groups.items():
            f = np.full((S, Z), base[states[0]])
            for j in after:
                rows = slice(None) if nxt[j] == WILDCARD else int(nxt[j])
                cols = slice(None) if obs[j] == WILDCARD else int(obs[j])
                f[rows, cols] = val[j]
            g = (Oa * f).sum(axis=1)
            R[a, states] = model.T[a][states] @ g
    return R
