"""IR-SIM underneath: the masked lidar sees through an invisible obstacle that still stops the
robot; a visible one shows in the scan; the bench's step is IR-SIM's own, to the bit."""

from __future__ import annotations

import math

import numpy as np
import pytest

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


class _Reference(Simulation):
    reference = True


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fast_step_is_irsim_step_to_the_bit(seed: int) -> None:
    """The bench's step (the robot alone stepped, the scan compiled) against IR-SIM's own
    ``EnvBase.step`` and ``Lidar2D.step``, side by side on a random scene: boxes seen and unseen
    by the lidar, a drive into walls and boxes (contacts, corners), a kidnap, a box taken away,
    put back and moved. Poses, speeds, contacts and ranges are equal, not close."""
    rng = np.random.default_rng(seed)
    floor = read_floor(scenario_path("nominal").parent / "office.map")
    # seed 0 starts on a cell's centre heading east: its diagonal beams meet the walls' corners
    # exactly (no clear hit), which the fast lidar settles as Lidar2D does, by GEOS
    start = (*floor.place("a"), 0.0) if seed == 0 else (8.0, 4.75,
                                                         float(rng.uniform(-np.pi, np.pi)))
    boxes = []
    for i in range(6):
        x, y = start[0] + rng.uniform(-4.0, 4.0), start[1] + rng.uniform(-2.0, 2.0)
        if math.hypot(x - start[0], y - start[1]) > 1.0:
            boxes.append(Obstacle((x, y, x + rng.uniform(0.1, 1.0), y + rng.uniform(0.1, 1.0)),
                                  visible=bool(i % 3), name=f"box{i}"))
    sims = [cls(floor, boxes, RobotSpec(), start, step_time=0.1,
                rng=np.random.default_rng(seed)) for cls in (Simulation, _Reference)]
    command, touched = (0.0, 0.0), 0
    for step in range(180):
        if step % 15 == 0:
            command = (float(rng.uniform(-0.2, 0.5)), float(rng.uniform(-1.2, 1.2)))
        if step == 60:
            pose = (start[0] + 2.0, start[1] + 0.3, 2.0)
            for sim in sims:
                sim.teleport(pose)
        for sim in sims:
            if step == 80 and boxes:
                sim.hide_obstacle(0)
            if step == 110 and boxes:
                sim.show_obstacle(0)
                sim.shift_obstacle(len(boxes) - 1, 0.3, -0.2)
            sim.step(*command)
        fast, reference = sims
        assert np.array_equal(fast.pose, reference.pose), step
        assert fast.velocity == reference.velocity
        assert fast.bumped == reference.bumped
        assert [r.normal.tolist() for r in fast._robot.contact.reports] == [
            r.normal.tolist() for r in reference._robot.contact.reports]
        assert np.array_equal(fast.lidar.range_data, reference.lidar.range_data), step
        assert np.array_equal(fast.lidar.valid, reference.lidar.valid)
        touched += bool(fast._robot.contact.reports)
    assert touched > 0  # the drive met walls or boxes
