"""Belief updates: the exact update of the paper's eq. 6, for one belief or a batch."""

from vigia.belief.exact import (
    BeliefUpdater,
    ImpossibleObservationWarning,
    OnImpossible,
    as_beliefs,
    describe_belief,
    kronecker_factors,
)

__all__ = [
    "BeliefUpdater",
    "ImpossibleObservationWarning",
    "OnImpossible",
    "as_beliefs",
    "describe_belief",
    "kronecker_factors",
]
