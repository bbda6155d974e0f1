"""The physical world of a bench run on IR-SIM: walls, obstacles, a diff-drive robot, a lidar.

IR-SIM does the kinematics, the contacts (``collision_mode: contact``: a robot that drives into a
solid obstacle stalls against it; the drive keeps pushing while the body stays), the geometry tree
and the ray casting. Two things are the bench's own: the lidar skips the obstacles marked
invisible (IR-SIM's ``unobstructed`` flag would take them out of the contacts too, so the filter
sits in the sensor), and all noise is drawn from the run's numpy Generator, never IR-SIM's.

A step (:meth:`Simulation.step`) runs IR-SIM's own stages of ``EnvBase.step`` in its order, on the
one object that moves: every wall and obstacle is a static IR-SIM object, whose step, status check
and contact sensor change nothing the bench reads, yet cost three quarters of a run when stepped.
The robot's kinematics, the contact candidates (from the same geometry tree, so in the same
order) and IR-SIM's contact solver are called as ``EnvBase.step`` calls them; the lidar keeps each
static object's boundary segments and casts the scan with :mod:`vigia.bench.raycast`. The result
is the same to the bit (tests/bench/test_simulation.py steps both side by side on random scenes,
``Simulation.reference`` being IR-SIM's own step).
"""

from __future__ import annotations

import contextlib
import functools
import io
import math
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import vigia.bench.raycast as raycast
from vigia.bench.floor import Floor
from vigia.extras import require

yaml = require("bench", "yaml")
with contextlib.redirect_stdout(io.StringIO()):  # IR-SIM prints its matplotlib backend attempts
    irsim = require("bench", "irsim")
    Lidar2D = require("bench", "irsim.world.sensors.lidar2d").Lidar2D
    _boundary_segments = require("bench", "irsim.lib.algorithm.ray_casting_2d").boundary_segments
    _contact = require("bench", "irsim.lib.algorithm.contact")
shapely = require("bench", "shapely")
STRtree = require("bench", "shapely.strtree").STRtree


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
        #: The beams in the carrier's frame: origin, end, origin, end, ... (2 per beam).
        self._body = shapely.get_coordinates(self._original_geometry)
        #: Each object's boundary segments, by id, with the geometry they were taken from.
        self._boundaries: dict[int, tuple[object, np.ndarray, np.ndarray]] = {}

    def _get_detected_objects(self, lidar_geometry: object) -> list:
        return [o for o in super()._get_detected_objects(lidar_geometry) if o.id not in self.hidden]

    def step(self, state: np.ndarray) -> None:
        """``Lidar2D.step`` without its shapely overhead (the bench sets no noise and reads no
        velocities): the beams moved with numpy by ``geometry_transform``'s own arithmetic, the
        objects near them from the geometry tree by the beams' bounds (what its query uses),
        their boundary segments kept while their geometry stays, the scan cast by
        :func:`vigia.bench.raycast.cast`. ``Lidar2D`` casts only against the objects the beams
        meet (a GEOS ``intersects``); every hit that is clear (:data:`raycast.CLEAR`) is on
        such an object, so only a scan with an unclear nearest hit (a beam grazing a corner or
        an edge) pays for that test. Only plots read the clipped beams; not kept."""
        self._state = state
        values = np.asarray(state, dtype=float).reshape(-1)
        x, y = values[0], values[1]
        cos_t, sin_t = np.cos(values[2]), np.sin(values[2])
        px, py = self._body[:, 0], self._body[:, 1]
        with np.errstate(all="ignore"):
            world = np.column_stack((px * cos_t - py * sin_t + x, px * sin_t + py * cos_t + y))
        origin = world[0]
        directions = (world[1::2] - origin) / self.range_max
        near = self._near(world)
        ranges, hit, clear = raycast.cast(origin, directions, *self._segments(near),
                                          self.range_max)
        if not clear[hit >= 0].all():
            beams = shapely.multilinestrings(shapely.linestrings(world.reshape(-1, 2, 2)))
            met = shapely.intersects(beams, [o._geometry for o in near]) if near else []
            ranges, hit, _ = raycast.cast(origin, directions, *self._segments(
                [o for o, m in zip(near, met, strict=True) if m]), self.range_max)
        in_band = (ranges >= self.range_min) & (ranges <= self.range_max)
        self.valid[:] = (hit >= 0) & in_band
        self.range_data[:] = np.clip(ranges, self.range_min, self.range_max)

    def _near(self, world: np.ndarray) -> list:
        """The objects whose bounds meet the beams' (``world``: origin, end per beam), in the
        tree's order, as ``Lidar2D._get_detected_objects`` selects them."""
        tree = self._env_param.GeometryTree
        if tree is None:
            return []
        low, high = world.min(axis=0), world.max(axis=0)
        objects = self._env_param.objects
        return [o for o in (objects[i] for i in
                            tree.query(shapely.box(low[0], low[1], high[0], high[1])))
                if o._id != self.obj_id and o._geometry_valid and not o.unobstructed
                and o.id not in self.hidden]

    def _segments(self, objects: list) -> tuple[np.ndarray, np.ndarray]:
        """The boundary segments of ``objects``, in order (each object's as IR-SIM lists them)."""
        parts = [p for p in (self._boundary(o) for o in objects) if len(p[0])]
        if not parts:
            empty = np.empty((0, 2))
            return empty, empty
        return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])

    def _boundary(self, obj: object) -> tuple[np.ndarray, np.ndarray]:
        geometry = obj._geometry  # type: ignore[attr-defined]
        kept = self._boundaries.get(obj.id)  # type: ignore[attr-defined]
        if kept is None or kept[0] is not geometry:
            if obj.shape == "map":  # type: ignore[attr-defined]
                raise NotImplementedError("the bench's lidar has no grid-map objects")
            kept = (geometry, *_boundary_segments([geometry]))
            self._boundaries[obj.id] = kept  # type: ignore[attr-defined]
        return kept[1], kept[2]


def _polygon(box: tuple[float, float, float, float]) -> dict[str, object]:
    x0, y0, x1, y1 = (float(v) for v in box)
    return {"shape": {"name": "polygon", "vertices": [[x0, y0], [x1, y0], [x1, y1], [x0, y1]]},
            "state": [0.0, 0.0, 0.0], "kinematics": {"name": "static"}}


class Simulation:
    """One IR-SIM environment, stepped at a fixed ``step_time`` with velocity commands."""

    #: Step with IR-SIM's own ``EnvBase.step`` and ``Lidar2D.step`` (every object stepped, the
    #: scan through shapely): the oracle the fast step is checked against (tests, and
    #: benchmarks/bench_speed.py's timing in one process). Set it on the class before a run.
    reference: bool = False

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
        self._static: object | None = None
        if self.env.objects[0] is not self._robot or len(self.env.robot_list) != 1:
            raise AssertionError("the bench's step needs the robot as IR-SIM's only robot, first")
        walls = len(config["obstacle"]) - len(obstacles)
        #: The scenario's obstacles as IR-SIM objects, in the scenario's order.
        self.obstacles = [self.env.obstacle_list[walls + i] for i in range(len(obstacles))]
        self._shift = [np.zeros(2) for _ in obstacles]
        hidden = frozenset(self.obstacles[i].id for i, o in enumerate(obstacles) if not o.visible)
        self.lidar = _MaskedLidar(
            self._robot.state[:3], self._robot.id, hidden, range_max=robot.lidar_range,
            angle_range=robot.lidar_fov, number=robot.lidar_beams)
        self.lidar.parent = self._robot
        if self.reference:
            self.lidar.step = functools.partial(Lidar2D.step, self.lidar)  # type: ignore[method-assign]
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
        """Drive with ``(v, w)`` for one ``step_time``: IR-SIM's ``EnvBase.step`` in contact mode
        as it acts on the robot (the module's docstring says why only on the robot)."""
        if self.reference:
            self.env.step(np.array([[v], [w]]))
            self.time += self.step_time
            return
        env, robot = self.env, self._robot
        env._bind_config()
        robot.step(np.array([[v], [w]]), sensor_step=False)
        # EnvBase._contact_candidates for the robot's pairs (the robot is object 0, so it is
        # every pair's first): static-static pairs are dropped by the solver unsolved, and the
        # robot's keep their order (the solver sorts them stably by distance from the walls),
        # which is the order of the tree IR-SIM builds after the kinematic step. With nothing
        # within the margin there are no pairs, and no tree is needed (the lidar's query skips
        # the robot, whose old bounds the tree then holds).
        margin = env._contact_margin()
        objects = env.objects
        x0, y0, x1, y1 = robot._geometry.bounds
        grown = shapely.box(x0 - margin, y0 - margin, x1 + margin, y1 + margin)
        touching = [robot]
        if self._static_tree().query(grown).size:
            env.build_tree()
            _, others = env._env_param.GeometryTree.query(np.array([grown], dtype=object))
            touching += [objects[j] for j in others.tolist()
                         if j > 0 and not objects[j].unobstructed]
        for obj in touching:
            obj.contact.clear()
        if len(touching) > 1:
            contacts = _contact.contact_step([(robot, o) for o in touching[1:]], margin=margin,
                                             step_time=env._world_param.step_time)
            if any(c.depth > 0 for c in contacts):
                env.build_tree()
        for obj in touching:
            obj.contact.tick(env._world_param.step_time)
        robot.sensor_step()
        env._world.step(objects)
        self.time += self.step_time

    def _static_tree(self) -> object:
        """A geometry tree of every object but the robot (they do not move by themselves)."""
        if self._static is None:
            self._static = STRtree([o.geometry for o in self.env.objects[1:]])
        return self._static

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
            self._static = None

    def show_obstacle(self, index: int) -> None:
        """Put the scenario's obstacle ``index`` back into the world (it appears)."""
        if not self.obstacle_present(index):
            self.env.add_object(self.obstacles[index])
            self._static = None

    def obstacle_present(self, index: int) -> bool:
        return self.obstacles[index] in self.env.objects

    def shift_obstacle(self, index: int, dx: float, dy: float) -> None:
        """Move the scenario's obstacle ``index`` by ``(dx, dy)`` metres."""
        self._shift[index] = self._shift[index] + (dx, dy)
        self.obstacles[index].set_state([*self._shift[index], 0.0])
        self.env.build_tree()
        self._static = None

    def obstacle_box(self, index: int) -> tuple[float, float, float, float]:
        """Where the scenario's obstacle ``index`` is now: its box's bounds."""
        x0, y0, x1, y1 = self.obstacles[index].geometry.bounds
        return float(x0), float(y0), float(x1), float(y1)
