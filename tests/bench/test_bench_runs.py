"""Supervised bench runs with the embedded model: the stack's own replanning, vigia's recoveries
(the paper's section 6.1) and the baselines, all through the same Supervisor and adapter."""

from __future__ import annotations

import numpy as np
import pytest

from vigia.bench.navigators import NAVIGATORS
from vigia.bench.runner import BenchRun, run_scenario
from vigia.bench.scenario import load_scenario
from vigia.bench.world import BenchWorld
from vigia.formats.embedded import robot_model
from vigia.supervisor import AdapterError


def _run(name: str, seed: int, navigator: str = "vigia") -> BenchRun:
    return run_scenario(load_scenario(name), robot_model(), seed=seed, navigator=navigator)


@pytest.mark.parametrize("navigator", NAVIGATORS)
def test_nominal_runs_need_no_recovery_under_any_navigator(navigator: str) -> None:
    run = _run("nominal", 1, navigator)
    assert run.reached_goal and run.ending == "reached"
    assert set(run.actions) == {"FP"}
    assert run.world.nav.failures == []


@pytest.mark.parametrize("navigator", NAVIGATORS)
def test_a_visible_trap_with_a_way_round_is_the_stacks_business(navigator: str) -> None:
    run = _run("local-minimum", 0, navigator)  # the U of boxes: the costmap marks it
    assert run.reached_goal and set(run.actions) == {"FP"}
    assert all(s.observation == "none" for s in run.result.steps)  # not even a false symptom


def test_a_blocked_corridor_is_replanned_round_by_the_stack() -> None:
    run = _run("blocked-corridor", 0)
    assert run.reached_goal and set(run.actions) == {"FP"}
    assert all(s.observation == "none" for s in run.result.steps)
    assert max(p[1] for p in run.world.log.truth) > 10.0  # it went by the north corridor


def test_invisible_obstacle_is_routed_round_by_a_new_path() -> None:
    run = _run("invisible-obstacle", 0)  # no SH first: stopped at it is not a motor fault
    assert run.reached_goal
    assert run.recoveries[-1] == "NP" and "SH" not in run.recoveries
    np_ = next(s for s in run.result.steps if s.action == "NP")
    assert np_.outcome == {"ALT"}


def test_blocked_path_with_no_alternative_is_given_up() -> None:
    run = _run("blocked-no-alternative", 0)  # not a motor fault: the stack says it has no path
    assert any("NVP" in s.observation for s in run.result.steps)
    assert "SH" not in run.recoveries
    assert not run.reached_goal and run.ending == "GU"
    assert run.recoveries[-1] == "GU"
    assert [r.ended for r in run.world.nav.results] == ["abandoned"]
    assert any(f.code == "NO_VALID_PATH" for f in run.world.nav.failures)  # typed


def test_lost_robot_relocalizes_and_arrives() -> None:
    run = _run("lost", 0)
    assert run.reached_goal and run.recoveries == ["RL"]
    assert any("SD" in s.observation for s in run.result.steps)  # it looked for landmarks


def test_kidnapped_robot_relocalizes_and_arrives() -> None:
    run = _run("kidnapped", 0)
    assert run.reached_goal and run.recoveries[-1] == "RL"


def test_degraded_motor_sends_for_help_then_arrives() -> None:
    run = _run("degraded-motor", 0)
    assert run.reached_goal and "SH" in run.recoveries
    sh = next(s for s in run.result.steps if s.action == "SH")
    assert "repaired the motor" in sh.outcome_note


def test_nav2s_tree_clears_then_round_robins_then_aborts() -> None:
    run = _run("degraded-motor", 0, "nav2")  # no progress at 5 % speed, whatever it does
    assert not run.reached_goal and run.ending == "GU"
    ran = [a for a in run.actions if a != "FP"]
    outer = [a for a in ran if a != "clear-local"]
    assert outer == ["clear", "spin", "wait", "backup", "clear", "spin", "GU"]  # 6 retries
    assert ran[0] == "clear-local"  # FollowPath's context clearing first
    steps = [s for s in run.result.steps if s.command == "spin"]
    assert steps and steps[0].action == "MA"  # a spin counts as Move Away for the belief


def test_runs_are_deterministic_per_seed() -> None:
    a, b = _run("local-minimum", 5), _run("local-minimum", 5)
    assert a.actions == b.actions
    assert np.array_equal(np.array(a.world.log.truth), np.array(b.world.log.truth))


def test_a_failing_bench_is_an_adapter_error_not_a_scored_run(
        monkeypatch: pytest.MonkeyPatch) -> None:
    def broken(self: BenchWorld) -> None:
        raise RuntimeError("the simulator broke")

    monkeypatch.setattr(BenchWorld, "step", broken)
    with pytest.raises(AdapterError, match=r"nominal\.toml: adapter \w+\(\) raised RuntimeError: "
                                           r"the simulator broke"):
        _run("nominal", 0)
