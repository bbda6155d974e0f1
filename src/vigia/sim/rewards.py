"""The exact reward ``R(a, s, s', z)`` of sampled steps, resolved as Cassandra's format says.

The last entry that matches wins; none matching gives 0. Entries that do not name ``s'`` or
``z`` ("flat" ones) are resolved ahead into an ``(A, S)`` table; only the entries that do are
matched per step, so models whose rewards depend on ``(a, s)`` alone cost one lookup.
"""

from __future__ import annotations

import numpy as np

from vigia.model import POMDP, WILDCARD

#: Detailed entries matched at once; bounds the ``(batch, entries)`` match matrix.
_ENTRY_SLICE = 256


class StepRewards:
    """Looks up ``R(a, s, s', z)`` for a batch of sampled steps."""

    def __init__(self, model: POMDP) -> None:
        rules = model.rewards
        S, A = model.num_states, model.num_actions
        order = np.arange(len(rules))
        flat = (rules.next_state == WILDCARD) & (rules.observation == WILDCARD)
        #: Position of the last flat entry matching ``(a, s)``, -1 when none.
        self._flat_position = np.full((A, S), -1, dtype=np.int64)
        for k in order[flat]:
            a = slice(None) if rules.action[k] == WILDCARD else rules.action[k]
            s = slice(None) if rules.state[k] == WILDCARD else rules.state[k]
            self._flat_position[a, s] = k
        values = np.append(rules.value, 0.0)  # position -1 reads the trailing 0
        self._flat_value = values[self._flat_position]
        detail = order[~flat]
        self._detail = (detail, rules.action[detail], rules.state[detail],
                        rules.next_state[detail], rules.observation[detail], rules.value[detail])
        #: The largest reward magnitude any step can get, for horizon bounds.
        self.max_abs = float(np.abs(values).max())

    def __call__(self, actions: np.ndarray, states: np.ndarray, next_states: np.ndarray,
                 observations: np.ndarray) -> np.ndarray:
        position = self._flat_position[actions, states]
        reward = self._flat_value[actions, states]
        order, ra, rs, rn, rz, rv = self._detail
        for lo in range(0, order.size, _ENTRY_SLICE):
            part = slice(lo, lo + _ENTRY_SLICE)
            match = ((ra[part] == WILDCARD) | (ra[part] == actions[:, None]))
            match &= (rs[part] == WILDCARD) | (rs[part] == states[:, None])
            match &= (rn[part] == WILDCARD) | (rn[part] == next_states[:, None])
            match &= (rz[part] == WILDCARD) | (rz[part] == observations[:, None])
            hit = match.any(axis=1)
            last = match.shape[1] - 1 - np.argmax(match[:, ::-1], axis=1)
            later = hit & (order[part][last] > position)
            position = np.where(later, order[part][last], position)
            reward = np.where(later, rv[part][last], reward)
        return reward
