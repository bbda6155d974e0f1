"""The event simulator and the batched Monte-Carlo evaluation (the paper's Figure 3).

:class:`Simulator` runs any POMDP with any :class:`~vigia.decision.base.Decisor` (or an
:class:`Oracle` such as OMNI, :class:`Omniscient`) over many episodes at once, with common random
numbers (:class:`CommonDraws`); :func:`evaluate` compares every strategy from the starts of
:func:`standard_starts`.
"""

from vigia.sim.baselines import (
    ConstantAction,
    ObservingDecisor,
    RoundRobinRecovery,
    robot_baselines,
)
from vigia.sim.evaluation import Evaluation, Row, evaluate
from vigia.sim.events import CommonDraws, RowSampler
from vigia.sim.oracle import Omniscient, Oracle
from vigia.sim.rewards import StepRewards
from vigia.sim.simulator import Simulator, Start, horizon_for, standard_starts

__all__ = [
    "CommonDraws",
    "ConstantAction",
    "Evaluation",
    "ObservingDecisor",
    "Omniscient",
    "Oracle",
    "RoundRobinRecovery",
    "Row",
    "RowSampler",
    "Simulator",
    "Start",
    "StepRewards",
    "evaluate",
    "horizon_for",
    "robot_baselines",
    "standard_starts",
]
