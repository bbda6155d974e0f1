"""The one interface every decisor follows: a belief in, an action and its reasons out.

A decisor is made from a model and what it was solved into (a COMDP policy, Q values, alpha
vectors; see :func:`vigia.solvers.solve`). The loop that runs it
(:func:`vigia.supervisor.step.step`, the simulator) calls, in this order: :meth:`Decisor.reset`
when an episode or run begins, then per step :meth:`Decisor.decide` (or
:meth:`Decisor.decide_batch` for many episodes at once) and, once the action is done and its
observation known, :meth:`Decisor.observe`. The simulator's
omniscient bound (OMNI) is no decisor: it reads the true state, which only a simulator knows
(:class:`vigia.sim.Oracle`).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np

from vigia.core.decision import TIE_TOLERANCE, Decision, first_best


class Decisor(ABC):
    """Maps a belief over states to an action."""

    #: The strategy's name as tables and the command line show it (``MLS``, ``D-QMDP``, ...).
    name: str
    #: Whether :meth:`decide` reads the belief; a simulator keeps no beliefs for one that does not.
    reads_belief: ClassVar[bool] = True

    @abstractmethod
    def decide(self, belief: np.ndarray) -> Decision:
        """The action for one belief ``(S,)``, with the reason; called once per supervision step."""

    def decide_batch(self, beliefs: np.ndarray) -> np.ndarray:
        """Actions ``(B,)`` for beliefs ``(B, S)``; override with a vectorized version."""
        return np.array([self.decide(b).action for b in beliefs], dtype=np.int64)

    def observe(self, action: int, observation: int) -> None:  # noqa: B027 - most ignore it
        """Take note of the action done and the observation it brought (indices of the model);
        called after each step, before the next :meth:`decide`."""

    def reset(self) -> None:  # noqa: B027 - most decisors are stateless
        """Forget any memory at the start of an episode or task (round-robin baselines use it)."""


class ObservingDecisor(Decisor):
    """A decisor that keeps a history of actions and observations, not only the belief.

    Its memory is per episode: the simulator calls :meth:`start_batch` before a batch of
    episodes, :meth:`decide_batch` with one belief row per episode, and :meth:`observe_batch`
    after each step; one run (the supervisor) is a batch of one, :meth:`observe` its update.
    """

    def reset(self) -> None:
        self.start_batch(1)

    def observe(self, action: int, observation: int) -> None:
        self.observe_batch(np.array([action], dtype=np.int64),
                           np.array([observation], dtype=np.int64))

    @abstractmethod
    def start_batch(self, size: int) -> None:
        """Begin ``size`` episodes with an empty history; called before their first decision."""

    @abstractmethod
    def observe_batch(self, actions: np.ndarray, observations: np.ndarray) -> None:
        """Take note of the actions ``(B,)`` done and observations ``(B,)`` got in the last step."""


__all__ = ["TIE_TOLERANCE", "Decision", "Decisor", "ObservingDecisor", "first_best"]
