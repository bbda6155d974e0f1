"""Nav2's default behavior tree as a decisor: the ``nav2`` and ``nav2+`` baselines.

``nav2_bt_navigator/behavior_trees/navigate_to_pose_w_replanning_and_recovery.xml`` (Nav2 jazzy)
as written, one supervision step at a time:

- ``RecoveryNode number_of_retries="6" name="NavigateRecovery"`` around the pipeline: at most six
  runs of its recovery branch in a navigation; the next failure aborts the task (GU, the cancel).
- ``RecoveryNode number_of_retries="1" name="ComputePathToPose"``: a planner failure the planner
  could be helped with (``WouldAPlannerRecoveryHelp``: ``UNKNOWN``, ``NO_VALID_PATH``,
  ``TIMEOUT``) clears the global costmap (``ClearGlobalCostmap-Context``) once; a second failure
  before the planner succeeds again fails the pipeline.
- ``RecoveryNode number_of_retries="1" name="FollowPath"``: a controller failure it could be
  helped with (``WouldAControllerRecoveryHelp``: ``UNKNOWN``, ``PATIENCE_EXCEEDED``,
  ``FAILED_TO_MAKE_PROGRESS``, ``NO_VALID_CONTROL``) clears the local costmap
  (``ClearLocalCostmap-Context``) once per run of the pipeline; the next fails it.
- The recovery branch: ``RoundRobin`` of ``ClearingActions`` (both costmaps), ``Spin
  spin_dist="1.57"``, ``Wait wait_duration="5.0"``, ``BackUp backup_dist="0.30"
  backup_speed="0.15"``, its place kept from one run to the next (BT.CPP halts a child only
  while it runs); a failure no recovery could help with (``START_OCCUPIED``, ``GOAL_OCCUPIED``)
  aborts at once.

The tree reacts to the stack's error codes, not to vigia's monitors: it reads them from an
adapter that reports them (:class:`~vigia.core.telemetry.ReportsStack`); without one, an EPS
after Follow Path stands for ``FAILED_TO_MAKE_PROGRESS`` (EPS is Nav2's progress checker). Its
behaviors run as stack commands (:attr:`~vigia.core.decision.Decision.command`); each counts, for
the belief the supervisor keeps beside it, as the model action with its effect (see
:data:`COUNTS_AS`). ``nav2+`` adds vigia's other recoveries to the round robin
(:data:`PLUS_ROUND_ROBIN`), with retries for as many turns of it as Nav2's tree has of its own.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from vigia.core.decision import Decision
from vigia.core.telemetry import ReportsStack
from vigia.decision.base import Decisor
from vigia.errors import ConfigError
from vigia.model import POMDP

#: ``NavigateRecovery``'s ``number_of_retries``.
RETRIES = 6
#: The recovery branch's round robin, in the tree's order.
ROUND_ROBIN: tuple[str, ...] = ("clear", "spin", "wait", "backup")
#: ``nav2+``'s round robin: vigia's recoveries that Nav2 has no behavior for (NP with its
#: marking, GO, RL, SH) each after one of Nav2's, so that every kind comes early in a turn.
PLUS_ROUND_ROBIN: tuple[str, ...] = ("clear", "NP", "spin", "GO", "wait", "RL", "backup", "SH")


def retries_for(round_robin: Sequence[str]) -> int:
    """``number_of_retries`` for a round robin of this length: as many turns of it as Nav2's
    default tree gets (6 retries over 4 behaviors, one and a half turns); 12 for nav2+'s 8."""
    return math.ceil(RETRIES * len(round_robin) / len(ROUND_ROBIN))
#: The model action each stack behavior counts as: a clearing forgets what blocked the map and
#: plans anew (NP, reporting ALT when a path is found); a spin, a wait, a backup move the robot
#: or hold it and observe nothing (MA).
COUNTS_AS: dict[str, str] = {"clear": "NP", "clear-global": "NP", "clear-local": "NP",
                             "spin": "MA", "wait": "MA", "backup": "MA"}
PLANNER_HELPED = frozenset({"UNKNOWN", "NO_VALID_PATH", "TIMEOUT"})
CONTROLLER_HELPED = frozenset({"UNKNOWN", "PATIENCE_EXCEEDED", "FAILED_TO_MAKE_PROGRESS",
                               "NO_VALID_CONTROL"})


class Nav2Tree(Decisor):
    """Nav2's navigate-to-pose tree with replanning and recovery (see the module's docstring);
    ``round_robin`` its recovery branch's behaviors, ``stack`` the adapter it reads error codes
    from."""

    reads_belief = False

    def __init__(self, model: POMDP, *, round_robin: Sequence[str] = ROUND_ROBIN,
                 stack: ReportsStack | None = None, name: str = "nav2") -> None:
        self.name, self.stack = name, stack
        self.round_robin = tuple(round_robin)
        self.retries = retries_for(self.round_robin)
        for needed in {"FP", "GU", *(COUNTS_AS.get(b, b) for b in self.round_robin)}:
            if needed not in model.actions:
                raise ConfigError(f"{name} needs the model action {needed!r}; "
                                  f"{model.source} has {', '.join(model.actions)}")
        self._index = {a: i for i, a in enumerate(model.actions)}
        self._eps = np.array(["EPS" in z.split("_") for z in model.observations])
        self.reset()

    def reset(self) -> None:
        self._task: int | None = None
        self._fresh_navigation()
        self._failure: tuple[str, str] | None = None

    def _fresh_navigation(self) -> None:
        self._recoveries, self._next = 0, 0
        self._local_cleared = self._global_cleared = False

    def observe(self, action: int, observation: int) -> None:
        if self.stack is None:
            failures: tuple[tuple[str, str], ...] = ()
            if action == self._index["FP"] and self._eps[observation]:
                failures = (("controller", "FAILED_TO_MAKE_PROGRESS"),)
            if action == self._index["GU"]:
                self._fresh_navigation()
        else:
            report = self.stack.stack_report()
            new_task = self._task is not None and report.task != self._task
            self._task = report.task
            if new_task:  # a new navigation: the tree starts afresh
                self._fresh_navigation()
                self._failure = None
                return
            failures = report.failures
        # A planner failure is met inside the pipeline (its context clearing and a new
        # ComputePathToPose, in the same tick); a controller failure stops FollowPath, so it is
        # the one the tree goes on with when a step brought both.
        controller = [f for f in failures if f[0] == "controller"]
        self._failure = (controller or list(failures) or [None])[0]
        if not any(server == "planner" for server, _ in failures):
            self._global_cleared = False  # ComputePathToPose succeeded: its RecoveryNode resets

    def decide(self, belief: np.ndarray) -> Decision:
        failure, self._failure = self._failure, None
        if failure is None:
            return self._run("FP", "no failure: follow the path (replanning at 1 Hz)")
        server, code = failure
        if server == "planner" and code in PLANNER_HELPED and not self._global_cleared:
            self._global_cleared = True
            return self._run("clear-global", f"ComputePathToPose failed ({code}): "
                             "ClearGlobalCostmap-Context")
        if server == "controller" and code in CONTROLLER_HELPED and not self._local_cleared:
            self._local_cleared = True
            return self._run("clear-local", f"FollowPath failed ({code}): "
                             "ClearLocalCostmap-Context")
        if code not in (PLANNER_HELPED if server == "planner" else CONTROLLER_HELPED):
            self._fresh_navigation()
            return self._run("GU", f"{server} failed ({code}), which no recovery helps: "
                             "abort the navigation")
        if self._recoveries >= self.retries:
            self._fresh_navigation()
            return self._run("GU", f"{server} failed ({code}) after {self.retries} "
                             "recoveries: NavigateRecovery aborts the navigation")
        self._recoveries += 1
        self._local_cleared = self._global_cleared = False  # the pipeline was halted
        behavior = self.round_robin[self._next]
        self._next = (self._next + 1) % len(self.round_robin)
        return self._run(behavior, f"{server} failed ({code}): recovery {self._recoveries} of "
                         f"{self.retries}, RoundRobin -> {behavior}")

    def _run(self, behavior: str, reason: str) -> Decision:
        counts_as = COUNTS_AS.get(behavior)
        return Decision(self._index[counts_as or behavior], self.name, reason,
                        command=behavior if counts_as else None)


__all__ = ["COUNTS_AS", "PLUS_ROUND_ROBIN", "RETRIES", "ROUND_ROBIN", "Nav2Tree", "retries_for"]
