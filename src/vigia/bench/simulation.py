"""The physical world of a bench run on IR-SIM: walls, obstacles, a diff-drive robot, a lidar.

IR-SIM does the kinematics, the contacts (``collision_mode: contact``: a robot that drives into a
solid obstacle stalls against it; the drive keeps pushing while the body stays), the geometry tree
and the ray casting. Two things are the bench's own: the lidar skips the obstacles marked
invisible (IR-SIM's ``unobstructed`` flag would take them out of the contacts too, so the filter
sits in the sensor), and all noise is drawn from the run's numpy Generator, never IR-SIM's.
"""

from __future__ import annotations

import contextlib
import io
import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vigia.bench.floor import Floor
from vigia.extras import require

yaml = require("bench", "yaml")
with contextlib.redirect_stdout(io.StringIO()):  # IR-SIM prints its matplotlib backend attempts
    irsim = require("bench", "irsim")
    Lidar2D = require("bench", "irsim.world.sensors.lidar2d").Lidar2D


@dataclass(frozen=True)
class Obstacle:
    """A box ``(x0, y0, x1, y1)`` in metres, not on the robot's map; ``visible`` to the lidar?"""

    box: tuple[float, float, float, float]
    visible: bool = True
    name: str = "obstacle"


@dataclass(frozen=True)
class RobotSpec:
    """The robot's body, drive limits and lidar; defaults near a Xavier-class indoor robot."""

    radius: float = 0.25
    max_speed: float = 0.5
    max_turn: float = 1.2
    acceleration: tuple[float, float] = (1.0, 3.0)
    lidar_range: float = 4.0
    lidar_fov: float = 1.5 * math.pi
    lidar_beams: int = 55
    lidar_noise: float = 0.01


class _MaskedLidar(Lidar2D):
    """IR-SIM's 2D lidar, blind to the objects whose ids are in ``hidden``."""

    def __init__(self, state: np.ndarray, obj_id: int, hidden: frozenset[int], **kwargs: object):
        super().__init__(state, obj_id, **kwargs)
        self.hidden = hidden

    def _get_detected_objects(self, lidar_geometry: object) -> list:
        return [o for o in super()._get_detected_objects(lidar_geometry) if o.id not in self.hidden]


def _polygon(box: tuple[float, float, float, float]) -> dict[str, object]:
    x0, y0, x1, y1 = (float(v) for v in box)
    return {"shape": {"name": "polygon", "vertices": [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]},
            "state": [0.0, 0.0, 0.0], "kinematics": {"name": "static"}}


class Simulation:
    """One IR-SIM environment, stepped at a fixed ``step_time`` with velocity commands."""

    def __init__(self, floor: Floor, obstacles: list[Obstacle], robot: RobotSpec,
                 start: tuple[float, float, float], *, step_time: float,
                 rng: np.random.Generator, absent: frozenset[str] = frozenset()) -> None:
        self.robot_spec, self.step_time, self.rng = robot, step_time, rng
        config = {
            "world": {"width": floor.width, "height": floor.height, "step_time": step_time,
                      "collision_mode": "contact"},
            "robot": [{
                "kinematics": {"name": "diff"},
                "shape": {"name": "circle", "radius": robot.radius},
                "state": [float(v) for v in start],
                "vel_max": [robot.max_speed, robot.max_turn],
                "vel_min": [-robot.max_speed, -robot.max_turn],
                "acce": list(robot.acceleration),
                "goal_threshold": 0.0,
            }],
            "obstacle": [_polygon(b) for b in floor.wall_boxes()]
            + [_polygon(o.box) for o in obstacles],
        }
        with tempfile.TemporaryDirectory() as folder:
            world = Path(folder) / "bench.yaml"
            world.write_text(yaml.safe_dump(config), encoding="utf-8")
            self.env = irsim.make(str(world), headless=True, log_level="ERROR",
                                  seed=int(rng.integers(2**31)))
        self._robot = self.env.robot
        walls = len(config["obstacle"]) - len(obstacles)
        #: The scenario's obstacles as IR-SIM objects, in the scenario's order.
        self.obstacles = [self.env.obstacle_list[walls + i] for i in range(len(obstacles))]
        self._shift = [np.zeros(2) for _ in obstacles]
        hidden = frozenset(self.obstacles[i].id for i, o in enumerate(obstacles) if not o.visible)
        self.lidar = _MaskedLidar(
            self._robot.state[:3], self._robot.id, hidden, range_max=robot.lidar_range,
            angle_range=robot.lidar_fov, number=robot.lidar_beams)
        self.lidar.parent = self._robot
        self._robot.sensors = [self.lidar]
        self._robot.lidar = self.lidar
        for i, o in enumerate(obstacles):
            if o.name in absent:
                self.hide_obstacle(i)
        self.lidar.step(self._robot.state[:3])
        self.time = 0.0

    @property
    def pose(self) -> np.ndarray:
        """The true pose ``(x, y, theta)``."""
        return self._robot.state[:3, 0].copy()

    @property
    def velocity(self) -> tuple[float, float]:
        """The body's true ``(v, w)`` over the last step (zero while stalled against a wall)."""
        v = self._robot.velocity
        return float(v[0, 0]), float(v[1, 0])

    @property
    def bumped(self) -> bool:
        """Whether the robot's front bumper (the front half of its body, +-60 degrees) touched
        something in the last step."""
        pose = self.pose
        heading = np.array([math.cos(pose[2]), math.sin(pose[2])])
        return any(float(r.normal @ heading) < -0.5 for r in self._robot.contact.reports)

    def step(self, v: float, w: float) -> None:
        """Drive with ``(v, w)`` for one ``step_time``."""
        self.env.step(np.array([[v], [w]]))
        self.time += self.step_time

    def scan(self) -> tuple[np.ndarray, np.ndarray]:
        """Beam angles (robot frame) and noisy ranges (``lidar_range`` where nothing is hit)."""
        ranges = self.lidar.range_data.copy()
        hit = ranges < self.robot_spec.lidar_range
        ranges[hit] += self.rng.normal(0.0, self.robot_spec.lidar_noise, int(hit.sum()))
        return self.lidar.angle_list, np.clip(ranges, 0.0, self.robot_spec.lidar_range)

    def teleport(self, pose: tuple[float, float, float]) -> None:
        """Put the robot at ``pose`` (a kidnap); the next step's sensors see the new place."""
        self._robot.set_state(list(pose))
        self.lidar.step(self._robot.state[:3])

    def hide_obstacle(self, index: int) -> None:
        """Take the scenario's obstacle ``index`` out of the world (it disappears)."""
        if self.obstacle_present(index):
            self.env.delete_object(self.obstacles[index].id)

    def show_obstacle(self, index: int) -> None:
        """Put the scenario's obstacle ``index`` back into the world (it appears)."""
        if not self.obstacle_present(index):
            self.env.add_object(self.obstacles[index])

    def obstacle_present(self, index: int) -> bool:
        return self.obstacles[index] in self.env.objects

    def shift_obstacle(self, index: int, dx: float, dy: float) -> None:
        """Move the scenario's obstacle ``index`` by ``(dx, dy)`` metres."""
        self._shift[index] = self._shift[index] + (dx, dy)
        self.obstacles[index].set_state([*self._shift[index], 0.0])
        self.env.build_tree()

    def obstacle_box(self, index: int) -> tuple[float, float, float, float]:
        """Where the scenario's obstacle ``index`` is now: its box's bounds."""
        x0, y0, x1, y1 = self.obstacles[index].geometry.bounds
        return float(x0), float(y0), float(x1), float(y1)
