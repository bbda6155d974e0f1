"""A flat model's joint states and observations read as components, and what each action observes.

A model compiled from a factored one carries its components as structure
(:class:`~vigia.model.pomdp.Parts`): which labels each joint state and observation holds. A plain
``.POMDP`` file has no structure; there the names, as vigia's export writes them (a joint name
is its non-nominal labels joined by ``_``, ``nominal`` / ``none`` when there is none), are the
only record of the components, and are read once, here. These helpers turn component sets into
indices and back, so that the supervisor can say which symptoms fired, which monitors an action
lets run (:func:`observable_components`, from ``O``), and displays can show each component's
marginal, for any model.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from weakref import WeakKeyDictionary

import numpy as np

from vigia.errors import UnknownNameError
from vigia.model.factored import NOMINAL, NONE
from vigia.model.pomdp import POMDP, Parts


def _from_names(model: POMDP) -> Parts:
    """The parts a plain file's joint names record (see the module's docs)."""
    def parts(name: str, empty: str) -> frozenset[str]:
        return frozenset() if name == empty else frozenset(name.split("_"))

    states = tuple(parts(s, NOMINAL) for s in model.states)
    observations = tuple(parts(z, NONE) for z in model.observations)
    order = dict.fromkeys(c for name in model.states if name != NOMINAL
                          for c in name.split("_"))
    fired = dict.fromkeys(c for name in model.observations if name != NONE
                          for c in name.split("_"))
    return Parts(tuple(order), states, tuple(fired), observations)


@dataclass(frozen=True)
class _Names:
    parts: Parts
    membership: np.ndarray  # (S, n) float: 1 where state s has component k
    observations: dict[frozenset[str], int]
    #: Per action, the observation components it can produce (from O).
    observable: tuple[frozenset[str], ...]


_cache: WeakKeyDictionary[POMDP, _Names] = WeakKeyDictionary()


def _names(model: POMDP) -> _Names:
    names = _cache.get(model)
    if names is None:
        parts = model.parts if model.parts is not None else _from_names(model)
        membership = np.array([[c in p for c in parts.state_components] for p in parts.states],
                              dtype=float).reshape(len(parts.states), len(parts.state_components))
        observable = []
        for a in range(model.num_actions):
            possible = np.flatnonzero(np.asarray(model.O[a].sum(axis=0)).ravel() > 0)
            observable.append(frozenset().union(*(parts.observations[z] for z in possible)))
        names = _Names(parts, membership,
                       {p: i for i, p in enumerate(parts.observations)}, tuple(observable))
        _cache[model] = names
    return names


def state_components(model: POMDP, s: int) -> frozenset[str]:
    """The components true in joint state ``s`` (empty for ``nominal``)."""
    return _names(model).parts.states[s]


def observation_components(model: POMDP, z: int) -> frozenset[str]:
    """The observation components fired in joint observation ``z`` (empty for ``none``)."""
    return _names(model).parts.observations[z]


def all_observation_components(model: POMDP) -> tuple[str, ...]:
    """Every observation component of ``model``, in declaration order."""
    return _names(model).parts.observation_components


def observable_components(model: POMDP, action: int) -> frozenset[str]:
    """The observation components ``action`` can produce: those fired in some observation that
    ``O[action]`` gives a positive probability from some next state (Table 4 of the paper, read
    from the model's numbers)."""
    return _names(model).observable[action]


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
    return {c: float(p) for c, p in zip(names.parts.state_components, probs, strict=True)}


def top_states(model: POMDP, belief: np.ndarray, count: int) -> tuple[tuple[str, float], ...]:
    """The ``count`` most probable states of ``belief`` with their probabilities, best first
    (ties: the lower index); states of probability 0 are left out."""
    order = np.argsort(-belief, kind="stable")[:count]
    return tuple((model.states[s], float(belief[s])) for s in order if belief[s] > 0)
