"""Supervised bench runs with the embedded model: the behaviours the paper's section 6.1 shows."""

from __future__ import annotations

import numpy as np
import pytest

from vigia.bench.runner import BenchRun, run_scenario
from vigia.bench.scenario import load_scenario
from vigia.bench.world import BenchWorld
from vigia.formats.embedded import robot_model
from vigia.supervisor import AdapterError


def _run(name: str, seed: int) -> BenchRun:
    return run_scenario(load_scenario(name), robot_model(), seed=seed)


@pytest.mark.parametrize(("name", "seed"), [("nominal", 0), ("nominal", 1), ("nominal", 2),
                                            ("nominal-long", 3), ("nominal-rooms", 4)])
def test_nominal_runs_reach_their_goals_without_recovery(name: str, seed: int) -> None:
    run = _run(name, seed)
    assert run.reached_goal and run.ending == "reached"
    assert set(run.actions) == {"FP"}
    assert run.duration < load_scenario(name).time_limit


def test_blocked_corridor_takes_go_then_np_and_gets_there() -> None:
    run = _run("blocked-corridor", 0)
    assert run.reached_goal
    assert run.recoveries == ["GO", "NP"]
    go, np_ = (next(s for s in run.result.steps if s.action == a) for a in ("GO", "NP"))
    assert go.outcome == frozenset() and np_.outcome == {"ALT"}
    before_go = [s for s in run.result.steps if s.t_end <= go.t_start]
    assert any("EPM" in s.observation for s in before_go)  # the position monitor fired


@pytest.mark.parametrize("seed", [0, 2])
def test_invisible_obstacle_takes_ma_then_np_and_gets_there(seed: int) -> None:
    run = _run("invisible-obstacle", seed)  # no SH first: stopped at it is not a motor fault
    assert run.reached_goal
    assert run.recoveries == ["MA", "NP"]
    ma = run.actions.index("MA")
    assert any("EPS" in s.observation and "EPM" in s.observation
               for s in run.result.steps[:ma])  # stopped at it, then pushing in place


def test_blocked_path_with_no_alternative_is_given_up() -> None:
    run = _run("blocked-no-alternative", 0)
    assert not run.reached_goal and run.ending == "GU"
    assert run.recoveries[-2:] == ["NP", "GU"]
    np_ = next(s for s in run.result.steps if s.action == "NP")
    assert np_.outcome == frozenset()  # no route round the boxes: no ALT
    assert [r.ended for r in run.world.nav.results] == ["abandoned"]
    assert run.duration < load_scenario("blocked-no-alternative").time_limit / 2


def test_lost_robot_relocalizes_and_arrives() -> None:
    run = _run("lost", 0)
    assert run.reached_goal and run.recoveries == ["RL"]
    assert any("SD" in s.observation for s in run.result.steps)  # it looked for landmarks


def test_kidnapped_robot_relocalizes_and_arrives() -> None:
    run = _run("kidnapped", 0)
    assert run.reached_goal and run.recoveries[-1] == "RL"
    assert any("SD" in s.observation for s in run.result.steps)  # it looked for landmarks


def test_local_minimum_is_left_by_a_new_path() -> None:
    run = _run("local-minimum", 0)
    assert run.reached_goal and "NP" in run.recoveries


def test_degraded_motor_sends_for_help_then_arrives() -> None:
    run = _run("degraded-motor", 0)
    assert run.reached_goal and "SH" in run.recoveries
    sh = next(s for s in run.result.steps if s.action == "SH")
    assert "repaired the motor" in sh.outcome_note


def test_wrong_direction_is_put_right_by_a_new_path() -> None:
    run = _run("wrong-direction", 0)
    assert run.reached_goal and "NP" in run.recoveries


def test_runs_are_deterministic_per_seed() -> None:
    a, b = _run("blocked-corridor", 5), _run("blocked-corridor", 5)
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
