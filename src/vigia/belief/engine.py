"""What the supervisor's loop asks of a belief, for a flat model and for a factored one alike.

The loop (:class:`vigia.supervisor.Supervisor`) starts a belief, turns the fired components into
an observation, steps (:func:`vigia.supervisor.step.step`: ``predict`` or ``update_or_predict``)
and records names, marginals and the most likely states. :class:`FlatEngine` does that on a
compiled :class:`~vigia.model.POMDP` (joint indices); :class:`~vigia.belief.factored.
FactoredFilter` on a :class:`~vigia.model.factored.FactoredModel` (values per component, for
models the flat path refuses). :func:`engine_for` picks by the model's type.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Protocol

import numpy as np

from vigia.belief.exact import BeliefUpdater
from vigia.belief.factored import FactoredFilter
from vigia.model import POMDP
from vigia.model.factored import FactoredModel
from vigia.model.joint import (
    all_observation_components,
    component_marginals,
    observable_components,
    observation_index,
    top_states,
)


class BeliefEngine(Protocol):
    """A belief for the supervisor's loop (``Belief`` and ``Observation`` are the engine's)."""

    def describe(self) -> str:
        """One line for the trace's header: what the belief is."""
        ...

    def start(self) -> object:
        """The model's start belief."""
        ...

    def observable(self) -> frozenset[str]:
        """The observation components some action can observe."""
        ...

    def observed_by(self, action: int) -> frozenset[str]:
        """The observation components ``action`` can observe (the supervisor runs the monitors
        that report one of them while ``action`` runs)."""
        ...

    def observation(self, fired: Iterable[str]) -> object:
        """The observation in which exactly the components ``fired`` fire."""
        ...

    def observation_name(self, observation: object) -> str:
        """Its joint name (``EPS_LD``, ``none``)."""
        ...

    def predict(self, belief: object, action: int) -> object:
        ...

    def update_or_predict(self, belief: object, action: int, observation: object
                          ) -> tuple[object, str | None]:
        ...

    def marginals(self, belief: object) -> dict[str, float]:
        """``P(label)`` per component value, as the trace records them."""
        ...

    def top(self, belief: object, count: int) -> tuple[tuple[str, float], ...]:
        """The ``count`` most likely joint states, best first."""
        ...


class FlatEngine(BeliefUpdater):
    """The exact updater of a compiled model, with the names the loop records."""

    def describe(self) -> str:
        return f"flat exact: {self.model.num_states} states, T and O compiled"

    def start(self) -> np.ndarray:
        return np.asarray(self.model.start, dtype=np.float64).copy()

    def observable(self) -> frozenset[str]:
        return frozenset(all_observation_components(self.model))

    def observed_by(self, action: int) -> frozenset[str]:
        return observable_components(self.model, action)

    def observation(self, fired: Iterable[str]) -> int:
        return observation_index(self.model, fired)

    def observation_name(self, observation: object) -> str:
        return self.model.observations[int(observation)]  # type: ignore[call-overload]

    def marginals(self, belief: np.ndarray) -> dict[str, float]:
        return component_marginals(self.model, belief)

    def top(self, belief: np.ndarray, count: int) -> tuple[tuple[str, float], ...]:
        return top_states(self.model, belief, count)


def engine_for(model: POMDP | FactoredModel) -> FlatEngine | FactoredFilter:
    """The flat engine for a compiled model, the factored filter (exact or projected, as it
    chooses) for a factored one."""
    if isinstance(model, FactoredModel):
        return FactoredFilter(model)
    return FlatEngine(model)
