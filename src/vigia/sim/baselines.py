"""Baselines that ignore the belief: what a robot without a supervisor would do.

:class:`ConstantAction` always does one action (on the robot, FP: follow the path and never
recover). :class:`RoundRobinRecovery` works like Nav2's default recovery tree: follow the path;
when a step of it ends with a symptom, run the next recovery of a fixed cycle, then follow the
path again; after ``tries`` recoveries in a row without a clean step, give up on the task.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from vigia.decision.base import Decision, Decisor, ObservingDecisor
from vigia.model import POMDP

#: The robot's recoveries in the order a round-robin tries them, and when it gives up.
ROBOT_RECOVERIES = ("NP", "MA", "RL", "GO")
#: Nav2's default ``number_of_retries`` of its navigate-to-pose tree.
NAV2_RETRIES = 6


class ConstantAction(Decisor):
    """Always the same action, whatever the belief."""

    reads_belief = False

    def __init__(self, model: POMDP, action: str, name: str = "NOMINAL") -> None:
        self.name = name
        self.action = model.action_index(action)

    def decide(self, belief: np.ndarray) -> Decision:
        return Decision(self.action, self.name, "always the same action")

    def decide_batch(self, beliefs: np.ndarray) -> np.ndarray:
        return np.full(len(beliefs), self.action, dtype=np.int64)


class RoundRobinRecovery(ObservingDecisor):
    """Nav2-style blind recoveries: ``nominal`` until a symptom, then the next of ``recoveries``.

    A symptom is any observation but ``quiet`` after the nominal action. ``tries`` recoveries
    without a quiet nominal step in between end in ``give_up``; the count then starts over.
    With ``forgive=False`` a quiet step does not reset the count: ``tries`` recoveries, then
    ``give_up``, whatever came between (as Nav2's RecoveryNode counts, per task).
    The position in the cycle is kept across symptoms, as Nav2's RoundRobin node keeps it.
    """

    name = "ROUND-ROBIN"
    reads_belief = False

    def __init__(self, model: POMDP, *, nominal: str, recoveries: Sequence[str], give_up: str,
                 quiet: str, tries: int = NAV2_RETRIES, forgive: bool = True) -> None:
        self.nominal = model.action_index(nominal)
        self.recoveries = np.array([model.action_index(a) for a in recoveries], dtype=np.int64)
        self.give_up = model.action_index(give_up)
        self.quiet = model.observation_index(quiet)
        self.tries, self.forgive = tries, forgive
        self.start_batch(1)

    def start_batch(self, size: int) -> None:
        self._symptom = np.zeros(size, dtype=bool)
        self._failures = np.zeros(size, dtype=np.int64)
        self._cycle = np.zeros(size, dtype=np.int64)

    def decide(self, belief: np.ndarray) -> Decision:
        action = int(self.decide_batch(belief[None])[0])
        reason = "a symptom after following the path" if self._symptom[0] else "no symptom"
        return Decision(action, self.name, reason)

    def decide_batch(self, beliefs: np.ndarray) -> np.ndarray:
        recover = self._symptom
        give_up = recover & (self._failures >= self.tries)
        action = np.where(recover, self.recoveries[self._cycle % self.recoveries.size],
                          self.nominal)
        return np.where(give_up, self.give_up, action)

    def observe_batch(self, actions: np.ndarray, observations: np.ndarray) -> None:
        followed = actions == self.nominal
        recovered = ~followed & (actions != self.give_up)
        self._cycle += recovered
        quiet = followed & (observations == self.quiet) & self.forgive
        self._failures = np.where(quiet, 0, self._failures + recovered)
        self._failures[actions == self.give_up] = 0
        self._symptom = followed & (observations != self.quiet)


def robot_baselines(model: POMDP) -> tuple[list[Decisor], list[str]]:
    """The baselines that apply to ``model``, and a note for each one left out.

    Both need the robot's action names (FP and the recoveries); a model without them gets none.
    """
    names = set(model.actions)
    needed = {"FP", "GU", *ROBOT_RECOVERIES}
    if not needed <= names or "none" not in model.observations:
        missing = sorted(needed - names) + ([] if "none" in model.observations
                                            else ["observation 'none'"])
        return [], [f"baselines NOMINAL and ROUND-ROBIN left out: the model lacks "
                    f"{', '.join(missing)} (they follow the robot's FP and recoveries)"]
    return [ConstantAction(model, "FP"),
            RoundRobinRecovery(model, nominal="FP", recoveries=ROBOT_RECOVERIES, give_up="GU",
                               quiet="none")], []


__all__ = ["NAV2_RETRIES", "ROBOT_RECOVERIES", "ConstantAction", "ObservingDecisor",
           "RoundRobinRecovery", "robot_baselines"]
