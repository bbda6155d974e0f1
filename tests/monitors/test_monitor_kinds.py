"""Each monitor fires on its symptom, stays quiet in nominal motion, and says why."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vigia.errors import ConfigError
from vigia.monitors import (
    LoopMonitor,
    MotionProgressMonitor,
    NoPathMonitor,
    ProgressMonitor,
    SpinMonitor,
    Watchdog,
)


def test_eps_fires_after_nav2_allowance_when_stuck(sample, times, symptoms):
    fired = symptoms(ProgressMonitor(), [sample(t) for t in times(11)])
    assert [s.t for s in fired] == pytest.approx([10.1 + k / 10 for k in range(10)])
    assert fired[-1].component == "EPS" and fired[-1].monitor == "EPS"
    assert "moved 0.00 m in 11.0 s" in fired[-1].why and "goal is 20.00 m away" in fired[-1].why
    assert fired[-1].numbers["seconds"] == pytest.approx(11.0)


def test_eps_quiet_when_moving_at_goal_or_not_asked_to_move(sample, times, fires_at):
    assert fires_at(ProgressMonitor(), [sample(t, x=0.3 * t) for t in times(60)]) is None
    at_goal = [sample(t, x=19.9) for t in times(60)]
    assert fires_at(ProgressMonitor(), at_goal) is None
    idle = [sample(t, path=None, goal=None) for t in times(60)]
    assert fires_at(ProgressMonitor(), idle) is None
    commanded = [sample(t, path=None, goal=None, v_cmd=0.2) for t in times(15)]
    assert fires_at(ProgressMonitor(), commanded) == pytest.approx(10.1)


def test_eps_baseline_follows_slow_progress(sample, times, fires_at):
    # 0.06 m/s: 0.6 m per 10 s, just above Nav2's 0.5 m radius: never fires.
    assert fires_at(ProgressMonitor(), [sample(t, x=0.06 * t) for t in times(120)]) is None
    assert fires_at(ProgressMonitor(), [sample(t, x=0.04 * t) for t in times(120)]) is not None


def test_epm_fires_on_wiggling_in_place_not_on_following(sample, times, symptoms, fires_at):
    wiggle = [sample(t, x=3.0, y=0.3 * math.sin(t), v=0.3, v_cmd=0.3) for t in times(20)]
    fired = symptoms(MotionProgressMonitor(), wiggle)
    assert fired[0].t == pytest.approx(5.0) and len(fired) == 151
    assert fired[0].component == "EPM"
    assert "progressed 0.00 m along the path in 5.0 s, 0% of the 1.50 m commanded" in fired[0].why
    follow = [sample(t, x=0.3 * t, v=0.3, v_cmd=0.3) for t in times(60)]
    assert fires_at(MotionProgressMonitor(), follow) is None


def test_epm_leaves_stopped_and_unplanned_robots_to_others(sample, times, fires_at):
    stopped = [sample(t, x=3.0, v=0.0, v_cmd=0.3) for t in times(30)]
    assert fires_at(MotionProgressMonitor(), stopped) is None
    blind = [sample(t, x=3.0, y=0.3 * math.sin(t), v=0.3, v_cmd=0.3, path=None, goal=None)
             for t in times(30)]
    assert fires_at(MotionProgressMonitor(), blind) is None
    slow_cmd = [sample(t, x=3.0, y=0.05 * math.sin(t), v=0.06, v_cmd=0.06) for t in times(30)]
    assert fires_at(MotionProgressMonitor(), slow_cmd) is None  # 0.3 m commanded < 0.5 m


def test_epm_measures_progress_towards_goal_without_plan(sample, times, fires_at):
    away = [sample(t, x=5.0, y=0.3 * t, v=0.3, v_cmd=0.3, path=None) for t in times(10)]
    assert fires_at(MotionProgressMonitor(), away) is not None
    toward = [sample(t, x=0.3 * t, v=0.3, v_cmd=0.3, path=None) for t in times(30)]
    assert fires_at(MotionProgressMonitor(), toward) is None


def test_epm_starts_over_on_a_new_goal(sample, times, fires_at):
    there = [sample(t, x=0.3 * t, v=0.3, v_cmd=0.3, path=None, goal=(6.0, 0.0)) for t in times(20)]
    back = [sample(20 + t, x=6.0 - 0.3 * t, v=0.3, v_cmd=0.3, path=None, goal=(0.0, 0.0))
            for t in times(20, start=0.1)]
    assert fires_at(MotionProgressMonitor(), there + back) is None


def test_ld_fires_when_a_circle_closes(sample, times, symptoms):
    # A circle of radius 1 m at 0.5 m/s: 2π m in 4π s; back within 0.5 m from ~11.6 s.
    circle = [sample(t, x=math.sin(0.5 * t), y=1 - math.cos(0.5 * t)) for t in times(13)]
    fired = symptoms(LoopMonitor(), circle)
    assert fired and 11.0 < fired[0].t < 12.6
    assert fired[0].component == "LD" and "of travel ago" in fired[0].why
    assert fired[0].numbers["travel"] >= 3.0 and fired[0].numbers["distance"] < 0.5


def test_ld_ignores_straight_runs_jitter_and_new_goals(sample, times, fires_at):
    assert fires_at(LoopMonitor(), [sample(t, x=0.3 * t) for t in times(60)]) is None
    rng = np.random.default_rng(7)
    jitter = [sample(t, x=float(rng.normal(0, 0.02)), y=float(rng.normal(0, 0.02)))
              for t in times(120)]
    assert fires_at(LoopMonitor(), jitter) is None
    there = [sample(t, x=0.5 * t, goal=(10.0, 0.0)) for t in times(10)]
    back = [sample(10 + t, x=5 - 0.5 * t, goal=(0.0, 0.0)) for t in times(10)]
    assert fires_at(LoopMonitor(), there + back) is None
    same_goal = [sample(10 + t, x=5 - 0.5 * t, goal=(10.0, 0.0)) for t in times(10)]
    assert fires_at(LoopMonitor(), there + same_goal) is not None


def test_sd_fires_after_a_full_turn_in_place(sample, times, symptoms):
    spin = [sample(t, theta=math.remainder(1.0 * t, 2 * math.pi), w=1.0) for t in times(10)]
    fired = symptoms(SpinMonitor(), spin)
    assert fired[0].t == pytest.approx(6.3) and len(fired) == 38
    assert fired[0].component == "SD" and "heading swept 361° in 6.3 s within 0.00 m" in \
        fired[0].why


def test_sd_ignores_noise_wiggles_and_turning_while_driving(sample, times, fires_at):
    rng = np.random.default_rng(3)
    noisy = [sample(t, theta=float(rng.normal(0, 0.3))) for t in times(120)]
    assert fires_at(SpinMonitor(), noisy) is None
    wiggle = [sample(t, theta=1.5 * math.sin(t)) for t in times(60)]
    assert fires_at(SpinMonitor(), wiggle) is None
    # Round and round a 2 m circle: it turns a lot but moves more than 0.5 m each time.
    drive = [sample(t, x=2 * math.sin(0.25 * t), y=2 - 2 * math.cos(0.25 * t),
                    theta=math.remainder(0.25 * t, 2 * math.pi)) for t in times(60)]
    assert fires_at(SpinMonitor(), drive) is None


def test_watchdog_allows_factor_times_the_path_time_plus_slack(sample, times, symptoms,
                                                              fires_at):
    path = np.array([[0.0, 0.0], [2.6, 0.0]])  # 10 s at 0.26 m/s: allowed 3 * 10 + 10 s
    stuck = [sample(t, x=0.0, path=path, goal=(2.6, 0.0)) for t in times(45)]
    fired = symptoms(Watchdog(), stuck)
    assert fired[0].t == pytest.approx(40.1)
    assert fired[0].component == "EPS" and "limit 40.0 s" in fired[0].why
    new_goal = [sample(t, path=path, goal=(2.6, 0.0)) for t in times(30)] + [
        sample(30 + t, path=path, goal=(2.6, 1.0)) for t in times(30, start=0.1)]
    assert fires_at(Watchdog(), new_goal) is None


def test_nvp_fires_once_the_plan_has_been_empty_for_a_replan(sample, times, symptoms, fires_at,
                                                             corridor):
    no_plan = np.empty((0, 2))
    fired = symptoms(NoPathMonitor(), [sample(t, path=no_plan) for t in times(2)])
    assert fired[0].t == pytest.approx(1.0) and len(fired) == 11
    assert fired[0].component == "NVP" and "no valid path to the goal (20.00, 0.00)" in fired[0].why
    # A plan back before the allowance restarts it; a plan not known (no plan topic) and a
    # robot without a goal say nothing.
    flicker = [sample(t, path=no_plan if round(10 * t) % 10 else corridor) for t in times(5)]
    assert fires_at(NoPathMonitor(), flicker) is None
    assert fires_at(NoPathMonitor(), [sample(t, path=None) for t in times(5)]) is None
    assert fires_at(NoPathMonitor(), [sample(t, path=no_plan, goal=None) for t in times(5)]) is None


def test_component_is_configurable_and_parameters_checked():
    assert Watchdog(component="LD").component == "LD"
    assert ProgressMonitor(name="EPS-slow").name == "EPS-slow"
    with pytest.raises(ConfigError, match=r"ratio must be a number between 0 and 1, got 1\.5"):
        MotionProgressMonitor(ratio=1.5)
    with pytest.raises(ConfigError, match="radius must be a number above 0, got True"):
        LoopMonitor(radius=True)
    with pytest.raises(ConfigError, match="max_gap must be a number above 0, got -1"):
        SpinMonitor(max_gap=-1)
