"""The global costmap: Nav2's layers and inflation, the planner on it, New Path's band."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vigia.bench.costmap import INSCRIBED, LETHAL, Costmap, CostmapSpec
from vigia.bench.floor import read_floor
from vigia.bench.scenario import scenario_path


@pytest.fixture(scope="module")
def floor():  # type: ignore[no-untyped-def]
    return read_floor(scenario_path("nominal").parent / "office.map")


def _costmap(floor) -> Costmap:  # type: ignore[no-untyped-def]
    return Costmap(floor, CostmapSpec(), robot_radius=0.25)


def test_inflation_is_nav2s_compute_cost(floor) -> None:  # type: ignore[no-untyped-def]
    costmap = _costmap(floor)
    row = costmap.cell_of(10.05, 4.75)[0]  # the south corridor, walls at y 4.0 and 5.5
    column = costmap.cost[:, costmap.cell_of(10.05, 4.75)[1]]
    wall = costmap.cell_of(10.05, 3.95)[0]
    assert column[wall] == LETHAL
    for cells in range(1, 5):
        d = cells * costmap.resolution
        expected = INSCRIBED if d <= 0.25 else int(252 * math.exp(-3.0 * (d - 0.25)))
        assert column[wall + cells] == expected
    assert column[row] < 60  # mid-corridor: cheap


def test_the_lidar_marks_within_range_and_raytracing_clears(floor) -> None:  # type: ignore[no-untyped-def]
    costmap = _costmap(floor)
    origin = np.array([8.0, 4.75])
    costmap.observe(origin, np.array([[10.0, 4.75], [8.0 + 2.6, 5.0]]))
    assert costmap.obstacles[costmap.cell_of(10.0, 4.75)]
    assert not costmap.obstacles[costmap.cell_of(10.6, 5.0)]  # beyond obstacle_max_range 2.5
    costmap.observe(origin, np.array([[10.5, 4.75]]))  # the box has gone: seen through
    assert not costmap.obstacles[costmap.cell_of(10.0, 4.75)]
    assert costmap.obstacles[costmap.cell_of(10.5, 4.75)]
    costmap.clear()
    assert not costmap.obstacles.any()


def test_plans_round_what_it_saw_and_fails_typed_when_sealed(floor) -> None:  # type: ignore[no-untyped-def]
    costmap = _costmap(floor)
    start, goal = (1.25, 4.75), (28.75, 4.75)
    path, why = costmap.plan(start, goal)
    assert why == "" and path is not None and abs(path[:, 1] - 4.75).max() < 0.3  # straight
    costmap.observe(np.array([19.0, 4.75]), np.array([[20.0, y] for y in np.arange(4.0, 5.6,
                                                                                   0.05)]))
    path, why = costmap.plan(start, goal)
    assert path is not None and path[:, 1].max() > 10.0  # round by the north corridor
    storage = costmap.band((15.75, 2.75), -math.pi / 2, 0.3, 1.5)  # the only way to storage
    costmap.mark(storage)
    path, why = costmap.plan(start, floor.place("f"))
    assert path is None and why == "NO_VALID_PATH"


def test_new_paths_band_spans_the_corridor_to_its_walls(floor) -> None:  # type: ignore[no-untyped-def]
    costmap = _costmap(floor)
    band = costmap.band((20.5, 4.75), 0.0, 0.3, 3.0)  # across the 1.5 m south corridor
    rows, cols = np.nonzero(band)
    ys = (rows + 0.5) * costmap.resolution
    assert ys.min() < 4.1 and ys.max() > 5.4 and not costmap.static[band].any()
    assert np.ptp((cols + 0.5) * costmap.resolution) <= 0.3 + 1e-9
