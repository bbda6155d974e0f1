"""The Nav2-style baseline: nominal runs arrive; a hardware fault gets the blind round robin."""

from __future__ import annotations

from vigia.bench import load_scenario, run_nav2


def test_nominal_run_needs_no_recovery() -> None:
    run = run_nav2(load_scenario("nominal"), seed=0)
    assert run.reached_goal and run.ending == "reached" and run.recoveries == []


def test_degraded_motor_gets_the_round_robin_then_an_abort() -> None:
    run = run_nav2(load_scenario("degraded-motor"), seed=0)
    assert not run.reached_goal and run.ending == "aborted"
    assert run.recoveries == ["replan", "spin", "wait", "backup", "clear", "spin", "abort"]
    assert [r.ended for r in run.world.nav.results] == ["abandoned"]
