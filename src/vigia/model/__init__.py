"""Models: the tabular POMDP every part of vigia uses, and (in :mod:`vigia.model.factored`) the
factored model language that compiles to it."""

from vigia.model.pomdp import (
    POMDP,
    ROW_TOLERANCE,
    WILDCARD,
    Matrix,
    RewardRules,
    Storage,
    check_consistency,
    choose_storage,
    consistency_problems,
)

__all__ = [
    "POMDP",
    "ROW_TOLERANCE",
    "WILDCARD",
    "Matrix",
    "RewardRules",
    "Storage",
    "check_consistency",
    "choose_storage",
    "consistency_problems",
]
