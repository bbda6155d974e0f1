"""Nav2's default tree as a decisor: context clearings, the round robin, six retries, the abort."""

from __future__ import annotations

import numpy as np
import pytest

from vigia.core.telemetry import StackReport
from vigia.decision.nav2 import PLUS_ROUND_ROBIN, Nav2Tree, retries_for
from vigia.errors import ConfigError
from vigia.model.robot import robot_model

STALLED = (("controller", "FAILED_TO_MAKE_PROGRESS"),)
NO_PATH = (("planner", "NO_VALID_PATH"),)


class FakeStack:
    """Reports what the test puts in, once."""

    def __init__(self) -> None:
        self.task, self.failures = 0, ()

    def stack_report(self) -> StackReport:
        report, self.failures = StackReport(self.task, self.failures), ()
        return report


def _drive(tree: Nav2Tree, stack: FakeStack, failures_per_step: list[tuple]) -> list[str]:
    """What the tree runs, step by step, when each step brings the given failures."""
    model = robot_model()
    belief = np.asarray(model.start)
    ran = []
    decision = tree.decide(belief)
    for failures in failures_per_step:
        stack.failures = failures
        tree.observe(decision.action, 0)
        decision = tree.decide(belief)
        ran.append(decision.command or model.actions[decision.action])
    return ran


def test_controller_failures_clear_locally_then_round_robin_six_times_then_abort() -> None:
    stack = FakeStack()
    tree = Nav2Tree(robot_model(), stack=stack)
    ran = _drive(tree, stack, [STALLED, ()] * 14)
    behaviors = [r for r in ran if r != "FP"]
    assert behaviors == ["clear-local", "clear", "clear-local", "spin", "clear-local", "wait",
                         "clear-local", "backup", "clear-local", "clear", "clear-local", "spin",
                         "clear-local", "GU"]


def test_a_planner_failure_clears_the_global_costmap_once_per_failure() -> None:
    stack = FakeStack()
    tree = Nav2Tree(robot_model(), stack=stack)
    ran = _drive(tree, stack, [NO_PATH, (), NO_PATH, NO_PATH])
    assert [r for r in ran if r != "FP"] == ["clear-global", "clear-global", "clear"]


def test_a_failure_no_recovery_helps_aborts_at_once_and_a_new_task_starts_afresh() -> None:
    stack = FakeStack()
    tree = Nav2Tree(robot_model(), stack=stack)
    assert _drive(tree, stack, [(("planner", "GOAL_OCCUPIED"),)]) == ["GU"]
    stack.task = 1
    assert _drive(tree, stack, [(), STALLED, STALLED]) == ["FP", "clear-local", "clear"]


def test_without_a_stack_report_eps_is_the_progress_checkers_failure() -> None:
    model = robot_model()
    tree = Nav2Tree(model)
    eps = model.observations.index("EPS")
    tree.observe(model.action_index("FP"), eps)
    assert tree.decide(np.asarray(model.start)).command == "clear-local"


def test_nav2_plus_gets_as_many_turns_of_its_round_robin() -> None:
    assert retries_for(PLUS_ROUND_ROBIN) == 12
    stack = FakeStack()
    tree = Nav2Tree(robot_model(), stack=stack, round_robin=PLUS_ROUND_ROBIN, name="nav2+")
    ran = [r for r in _drive(tree, stack, [STALLED, ()] * 26) if r not in ("FP", "clear-local")]
    assert ran == [*PLUS_ROUND_ROBIN, *PLUS_ROUND_ROBIN[:4], "GU"]


def test_a_model_without_the_actions_is_refused() -> None:
    with pytest.raises(ConfigError, match="needs the model action 'XX'"):
        Nav2Tree(robot_model(), round_robin=("XX",))
