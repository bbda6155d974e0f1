"""The exact reward ``R(a, s, s', z)`` of sampled steps, resolved as Cassandra's format says.

The last entry that matches wins; none matching gives 0. The entries are written, in order,
into a table over ``(a, s)`` and those of ``s'`` and ``z`` that some entry names, so a step
costs one lookup. Where that table would be too large (big models whose rewards name next
states), the entries that name ``s'`` or ``z`` are matched per step instead.
"""

from __future__ import annotations

import numpy as np

from vigia.model import POMDP, WILDCARD

#: The most numbers the reward table may hold before lookups fall back to matching entries.
TABLE_BUDGET = 1 << 23
#: Entries matched at once when matching; bounds the ``(batch, entries)`` match matrix.
_ENTRY_SLICE = 256


def _fill(shape: tuple[int, ...], columns: list[np.ndarray], values: np.ndarray,
          empty: float = 0.0) -> np.ndarray:
    """A table of ``shape``: ``empty``, then each entry written in order (a wildcard fills its
    axis), so each cell holds the last entry that matches it."""
    table = np.full(shape, empty, dtype=values.dtype)
    for k, value in enumerate(values):
        table[tuple(slice(None) if c[k] == WILDCARD else c[k] for c in columns)] = value
    return table


class StepRewards:
    """Looks up ``R(a, s, s', z)`` for a batch of sampled steps."""

    def __init__(self, model: POMDP) -> None:
        r = model.rewards
        S, A, Z = model.num_states, model.num_actions, model.num_observations
        names_next = bool(np.any(r.next_state != WILDCARD))
        names_obs = bool(np.any(r.observation != WILDCARD))
        #: Which of (s', z) the table is indexed by.
        self._axes = (names_next, names_obs)
        shape = (A, S, *((S,) if names_next else ()), *((Z,) if names_obs else ()))
        if np.prod(shape, dtype=np.float64) <= TABLE_BUDGET:
            columns = [r.action, r.state, *([r.next_state] if names_next else []),
                       *([r.observation] if names_obs else [])]
            self._table = _fill(shape, columns, r.value)
            self._detail = None
        else:
            flat = (r.next_state == WILDCARD) & (r.observation == WILDCARD)
            order = np.arange(len(r))
            self._axes = (False, False)
            self._table = _fill((A, S), [r.action[flat], r.state[flat]], r.value[flat])
            # Position of the last flat entry for each (a, s), to let later entries override.
            self._flat_position = _fill((A, S), [r.action[flat], r.state[flat]], order[flat],
                                        empty=-1)
            d = order[~flat]
            self._detail = (d, r.action[d], r.state[d], r.next_state[d], r.observation[d],
                            r.value[d])
        #: The largest reward magnitude any step can get, for horizon bounds.
        self.max_abs = float(np.abs(r.value).max()) if len(r) else 0.0

    def __call__(self, actions: np.ndarray, states: np.ndarray, next_states: np.ndarray,
                 observations: np.ndarray) -> np.ndarray:
        names_next, names_obs = self._axes
        index = (actions, states, *((next_states,) if names_next else ()),
                 *((observations,) if names_obs else ()))
        reward = self._table[index]
        if self._detail is None:
            return reward
        position = self._flat_position[actions, states]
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
