"""Joint names of a flat model read back as components.

A compiled factored model (and its plain export) names a joint state by its non-nominal components
joined by ``_`` (``nominal`` when none) and a joint observation by its fired components (``none``).
These helpers turn names into component sets and back, so that monitors can say which symptoms
fired and displays can show each component's marginal, for any model named this way.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from weakref import WeakKeyDictionary

import numpy as np

from vigia.errors import UnknownNameError
from vigia.model.factored import NOMINAL, NONE
from vigia.model.pomdp import POMDP


def _parts(name: str, empty: str) -> frozenset[str]:
    return frozenset() if name == empty else frozenset(name.split("_"))


@dataclass(frozen=True)
class _Names:
    states: tuple[frozenset[str], ...]
    components: tuple[str, ...]  # in order of first appearance, i.e. declaration order
    membership: np.ndarray  # (S, n) float: 1 where state s has component k
    observations: dict[frozenset[str], int]


_cache: WeakKeyDictionary[POMDP, _Names] = WeakKeyDictionary()


def _names(model: POMDP) -> _Names:
    names = _cache.get(model)
    if names is None:
        states = tuple(_parts(s, NOMINAL) for s in model.states)
        components = tuple(dict.fromkeys(
            c for name in model.states if name != NOMINAL for c in name.split("_")))
        membership = np.array([[c in parts for c in components] for parts in states], dtype=float)
        observations = {_parts(z, NONE): i for i, z in enumerate(model.observations)}
        names = _Names(states, components, membership.reshape(len(states), len(components)),
                       observations)
        _cache[model] = names
    return names


def state_components(model: POMDP, s: int) -> frozenset[str]:
    """The components true in joint state ``s`` (empty for ``nominal``)."""
    return _names(model).states[s]


def observation_components(model: POMDP, z: int) -> frozenset[str]:
    """The observation components fired in joint observation ``z`` (empty for ``none``)."""
    return _parts(model.observations[z], NONE)


def observation_index(model: POMDP, fired: Iterable[str]) -> int:
    """The joint observation in which exactly the components ``fired`` fire."""
    key = frozenset(fired)
    index = _names(model).observations.get(key)
    if index is None:
        name = "_".join(sorted(key)) or NONE
        raise UnknownNameError("observation", name, model.observations)
    return index


def component_marginals(model: POMDP, belief: np.ndarray) -> dict[str, float]:
    """``P(component true)`` under ``belief`` for each state component, in declaration order."""
    names = _names(model)
    probs = np.asarray(belief, dtype=np.float64) @ names.membership
    return {c: float(p) for c, p in zip(names.components, probs, strict=True)}


def top_states(model: POMDP, belief: np.ndarray, count: int) -> tuple[tuple[str, float], ...]:
    """The ``count`` most probable states of ``belief`` with their probabilities, best first
    (ties: the lower index); states of probability 0 are left out."""
    order = np.argsort(-belief, kind="stable")[:count]
    return tuple((model.states[s], float(belief[s])) for s in order if belief[s] > 0)
