"""IR-SIM underneath: the masked lidar sees through an invisible obstacle that still stops the
robot; a visible one shows in the scan."""

from __future__ import annotations

import numpy as np

from vigia.bench.floor import read_floor
from vigia.bench.scenario import scenario_path
from vigia.bench.simulation import Obstacle, RobotSpec, Simulation


def _drive_into(visible: bool) -> Simulation:
    floor = read_floor(scenario_path("nominal").parent / "office.map")
    sim = Simulation(floor, [Obstacle((10.0, 4.0, 10.3, 5.5), visible=visible)], RobotSpec(),
                     (8.0, 4.75, 0.0), step_time=0.1, rng=np.random.default_rng(1))
    for _ in range(60):
        sim.step(0.5, 0.0)
    return sim


def test_invisible_obstacle_is_solid_but_unseen() -> None:
    sim = _drive_into(visible=False)
    assert abs(sim.pose[0] - (10.0 - RobotSpec().radius)) < 0.02  # stalled against it
    assert sim.bumped and abs(sim.velocity[0]) < 0.02
    angles, ranges = sim.scan()
    ahead = np.abs(angles) < 0.1
    assert ranges[ahead].min() > 3.0  # the lidar sees the corridor beyond


def test_visible_obstacle_is_in_the_scan() -> None:
    sim = _drive_into(visible=True)
    angles, ranges = sim.scan()
    assert ranges[np.abs(angles) < 0.1].min() < RobotSpec().radius + 0.05
