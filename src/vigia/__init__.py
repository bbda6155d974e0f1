"""vigia: a stochastic execution supervisor for mobile robots.

Monitors turn a robot's telemetry into symptoms; a POMDP over exception situations turns symptoms
and action outcomes into a belief over causes; a decisor picks the next action from that belief.
After Fernández, Simmons, Sanz and Diéguez, "A robust stochastic supervision architecture for an
indoor mobile robot".
"""

from vigia.errors import (
    ConfigError,
    ImpossibleObservationError,
    MemoryBudgetError,
    ModelError,
    ParseError,
    UnknownNameError,
    VigiaError,
)
from vigia.formats import load_model
from vigia.model import POMDP, RewardRules, check_consistency, consistency_problems

__version__ = "0.1.0"

__all__ = [
    "POMDP",
    "ConfigError",
    "ImpossibleObservationError",
    "MemoryBudgetError",
    "ModelError",
    "ParseError",
    "RewardRules",
    "UnknownNameError",
    "VigiaError",
    "__version__",
    "check_consistency",
    "consistency_problems",
    "load_model",
]
