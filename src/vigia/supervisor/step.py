"""One supervision step: the belief update, the decisor's note of it, the next decision.

Every loop of vigia runs its steps through :func:`step`: the :class:`~vigia.supervisor.Supervisor`
(live, bench, bag replay) and the scripted runs of :mod:`vigia.explain`; the simulator's batched
path does the same arithmetic for many episodes at once and is tested against it. The order is
the standard of docs/architecture.md: update the belief with ``(action, observation)``, let the
decisor observe them, decide. What happened comes back in a :class:`StepResult`; nothing is
raised or warned for an observation the model calls impossible.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vigia.belief import BeliefUpdater
from vigia.core.decision import Decision
from vigia.decision.base import Decisor


@dataclass(frozen=True, eq=False)
class StepResult:
    """What one step did.

    ``belief`` is the belief after the step; ``observation`` the joint observation's index, or
    ``None`` when the step observed nothing usable (the belief is then only predicted);
    ``impossible`` says why the belief is only predicted when the model gives the observation
    probability 0 (``None`` otherwise); ``decision`` is the next action and its reason.
    """

    belief: np.ndarray
    decision: Decision
    observation: int | None
    impossible: str | None = None


def step(updater: BeliefUpdater, decisor: Decisor, belief: np.ndarray, action: int,
         observation: int | None) -> StepResult:
    """Do one step of ``updater``'s model: ``action`` was done from ``belief`` and brought
    ``observation`` (``None``: nothing usable was observed, so the belief is the prediction
    ``b T[a]`` and the decisor observes nothing); then the decisor decides the next action."""
    impossible = None
    if observation is None:
        belief = updater.predict(belief, action)
    else:
        belief, impossible = updater.update_or_predict(belief, action, observation)
        decisor.observe(action, observation)
    return StepResult(belief, decisor.decide(belief), observation, impossible)


__all__ = ["StepResult", "step"]
