"""The scenario's events in a run: each trigger (time, place, task, recovery) and each kind."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from vigia.bench.scenario import load_scenario
from vigia.bench.world import BenchWorld

FLOOR = "############\n#..........#\n#.a......b.#\n#..........#\n############\n"


def _world(tmp_path: Path, body: str, goals: str = '["b"]') -> BenchWorld:
    (tmp_path / "strip.map").write_text(FLOOR)
    path = tmp_path / "s.toml"
    path.write_text(f'floor = "strip.map"\ncell = 1.0\nstart = "a"\ngoals = {goals}\n'
                    f'time_limit = 60\n{body}')
    return BenchWorld(load_scenario(str(path)), np.random.default_rng(0))


def _until(world: BenchWorld, t: float) -> None:
    world.start("FP") if world.behavior is None else None
    world.advance_to(t)


TROLLEY = '[[obstacles]]\nname = "trolley"\nbox = [6.0, 1.0, 6.5, 1.5]\n'


def test_an_obstacle_appears_moves_and_disappears_at_its_times(tmp_path: Path) -> None:
    world = _world(tmp_path, TROLLEY + "".join(
        f'[[faults]]\nkind = "{k}"\nobstacle = "trolley"\nat = {t}\n{extra}'
        for k, t, extra in [("appear", 1.0, ""), ("move", 2.0, "by = [0.0, 1.0]\n"),
                            ("move", 3.0, "by = [1.0, 0.0]\nspeed = 0.5\n"),
                            ("disappear", 6.0, "")]))
    assert not world.sim.obstacle_present(0)  # an obstacle an event brings is absent before
    _until(world, 0.95)
    assert not world.sim.obstacle_present(0)
    _until(world, 1.15)
    assert world.sim.obstacle_present(0)
    _until(world, 2.15)
    assert world.sim.obstacle_box(0) == pytest.approx((6.0, 2.0, 6.5, 2.5))
    _until(world, 4.15)  # half way along a 1 m move at 0.5 m/s
    assert world.sim.obstacle_box(0)[0] == pytest.approx(6.55, abs=0.06)
    _until(world, 5.5)
    assert world.sim.obstacle_box(0) == pytest.approx((7.0, 2.0, 7.5, 2.5))
    _until(world, 6.15)
    assert not world.sim.obstacle_present(0)
    assert [e[1] for e in world.log.events] == [
        "trolley appears", "trolley moves", "trolley moves", "trolley disappears"]


def test_the_lidar_sees_an_obstacle_only_while_it_is_there(tmp_path: Path) -> None:
    world = _world(tmp_path, TROLLEY.replace("[6.0, 1.0, 6.5, 1.5]", "[3.5, 1.5, 4.0, 3.5]")
                   + '[[faults]]\nkind = "appear"\nobstacle = "trolley"\nat = 0.5\n')
    world.start("GU")  # stands still
    nearest = []
    for t in (0.3, 1.0):
        world.advance_to(t)
        ahead = world.points[(np.abs(world.points[:, 1]) < 0.2) & (world.points[:, 0] > 0)]
        nearest.append(float(ahead[:, 0].min()) if len(ahead) else 9.0)
    assert nearest[0] > 3.0 and nearest[1] < 1.6


def test_a_place_trigger_fires_when_the_robot_truly_gets_there(tmp_path: Path) -> None:
    world = _world(tmp_path, '[[faults]]\nkind = "motor"\nfactor = 0.5\nnear = [5.0, 2.5]\n'
                             'radius = 0.5\n')
    _until(world, 1.0)
    assert world.motor == 1.0
    while world.motor == 1.0 and world.time < 30:
        world.step()
    assert math.hypot(world.sim.pose[0] - 5.0, world.sim.pose[1] - 2.5) <= 0.55
    assert world.motor == 0.5


def test_a_jump_moves_the_estimate_in_x_y_and_heading(tmp_path: Path) -> None:
    world = _world(tmp_path, '[[faults]]\nkind = "jump"\nat = 1.0\ndx = 2.0\ndy = -0.5\n'
                             'heading = 30\n')
    _until(world, 0.95)
    before = world.nav.pose - world.sim.pose
    _until(world, 1.15)
    after = world.nav.pose - world.sim.pose
    assert after[0] - before[0] == pytest.approx(2.0, abs=0.1)
    assert after[1] - before[1] == pytest.approx(-0.5, abs=0.1)
    assert after[2] - before[2] == pytest.approx(math.radians(30), abs=0.05)


def test_a_kidnap_to_a_pose_and_a_fault_after_a_task(tmp_path: Path) -> None:
    world = _world(tmp_path, '[[faults]]\nkind = "kidnap"\nafter_task = 1\ndelay = 0.5\n'
                             'pose = [5.0, 3.3]\nheading = 90\n', goals='["b", "a"]')
    world.start("FP")
    while not world.nav.results and world.time < 40:
        world.step()
    assert world.nav.results and world.nav.results[0].ended == "reached"
    ended = world.time
    world.advance_to(ended + 0.35)
    assert world.sim.pose[1] < 2.7
    world.advance_to(ended + 0.75)
    assert world.sim.pose[:2] == pytest.approx((5.0, 3.3), abs=0.1)
    assert world.sim.pose[2] == pytest.approx(math.pi / 2, abs=0.4)


def test_a_fault_after_a_recovery_waits_for_it_to_end(tmp_path: Path) -> None:
    world = _world(tmp_path, '[[faults]]\nkind = "motor"\nfactor = 0.2\n'
                             'after_recovery = "RL"\n')
    world.start("MA")
    world.advance_to(0.5)
    world.start("RL")  # MA ended: no trigger (it waits for RL)
    world.advance_to(1.0)
    assert world.motor == 1.0
    world.start("FP")  # RL ended
    world.advance_to(1.25)
    assert world.motor == 0.2
