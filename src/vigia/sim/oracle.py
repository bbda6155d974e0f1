"""Oracles: policies that read the true state, which only a simulator knows.

OMNI, the COMDP policy applied to the true state, is the upper bound the paper compares the
decisors with (its Figure 3). It is no :class:`~vigia.decision.base.Decisor`: a robot has no
true state to give it, so only :class:`~vigia.sim.Simulator` runs it.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from vigia.errors import VigiaError
from vigia.model import POMDP
from vigia.solvers.mdp import MDPSolution


class Oracle(ABC):
    """Maps true states to actions (the simulator calls :meth:`act_batch` each step)."""

    #: The name tables show.
    name: str

    @abstractmethod
    def act_batch(self, states: np.ndarray) -> np.ndarray:
        """Actions ``(B,)`` for the true states ``(B,)`` of a batch of episodes."""


class Omniscient(Oracle):
    """OMNI: the COMDP policy in the true state."""

    name = "OMNI"

    def __init__(self, model: POMDP, mdp: MDPSolution) -> None:
        self.model, self.policy = model, mdp.policy

    def act_batch(self, states: np.ndarray) -> np.ndarray:
        states = np.asarray(states, dtype=np.int64)
        S = self.model.num_states
        if states.size and (states.min() < 0 or states.max() >= S):
            raise VigiaError(f"true states must lie in 0..{S - 1}, got {states!r}")
        return self.policy[states]
