"""The A* planner on the office floor."""

from __future__ import annotations

import numpy as np

from vigia.bench.floor import read_floor
from vigia.bench.planner import GridPlanner
from vigia.bench.scenario import scenario_path
from vigia.monitors.geometry import distance_along


def _office():
    return read_floor(scenario_path("nominal").parent / "office.map")


def test_path_keeps_off_walls_and_is_short() -> None:
    floor = _office()
    planner = GridPlanner(floor, radius=0.3)
    path = planner.plan(floor.place("a"), floor.place("b"))
    assert path is not None
    assert np.allclose(path[0], floor.place("a")) and np.allclose(path[-1], floor.place("b"))
    assert all(planner.is_free(x, y) for x, y in path[1:-1])
    straight = np.hypot(*np.subtract(floor.place("b"), floor.place("a")))
    assert straight <= distance_along(path, *path[0]) < 1.05 * straight


def test_marks_force_the_way_round_and_can_cut_every_way() -> None:
    floor = _office()
    planner = GridPlanner(floor, radius=0.3)
    direct = planner.plan(floor.place("a"), floor.place("b"))
    planner.mark_blocked(20.5, 4.75, 0.8)  # across the south corridor
    around = planner.plan(floor.place("a"), floor.place("b"))
    assert direct is not None and around is not None
    assert around[:, 1].max() > 12.0  # by the north corridor
    assert distance_along(around, *around[0]) > distance_along(direct, *direct[0]) + 10
    planner.mark_blocked(15.75, 2.75, 0.8)  # the only corridor to the storage room
    assert planner.plan(floor.place("a"), floor.place("f")) is None
    planner.clear_marks()
    assert planner.plan(floor.place("a"), floor.place("f")) is not None
