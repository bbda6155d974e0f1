"""The bench's ground truth: which of the model's components are truly active, at any time.

The bench knows what the robot cannot, and says it in the paper's terms (Table 1) so that
learning can use labeled runs. Each component is a stated geometric or mechanical fact:

- ``NNP`` the plan crosses an obstacle that is not on the map (or there is no plan);
- ``HP`` the motor runs below full speed (a hardware fault until Send Help);
- ``RT`` the robot, driving FP on a motor that works and a plan no obstacle crosses, has stayed
  within :data:`STUCK_RADIUS` m for :data:`STUCK_TIME` s (a trap of the reactive layer);
- ``PP`` an obstacle the lidar cannot see is within :data:`UNSEEN_RANGE` m of the robot;
- ``WD`` the controller follows another route than the plan it publishes (a stale route);
- ``LST`` the pose estimate is off by more than :data:`LOST_DISTANCE` m or
  :data:`LOST_HEADING` rad;
- ``NNA`` the plan is blocked (NNP) and no path leads from the robot's true position to the goal
  around every obstacle.
"""

from __future__ import annotations

import numpy as np

from vigia.bench.costmap import Costmap, CostmapSpec
from vigia.bench.world import BenchWorld

STUCK_RADIUS, STUCK_TIME = 0.2, 5.0
UNSEEN_RANGE = 1.0
LOST_DISTANCE, LOST_HEADING = 1.0, 0.35
#: Path points this close to an obstacle's box (beyond the robot's radius) block it.
BLOCK_MARGIN = 0.05


class GroundTruth:
    """The components truly active in a world; build one per run (it caches a costmap that
    knows every obstacle)."""

    def __init__(self, world: BenchWorld) -> None:
        self.world = world
        self._boxes = np.array([o.box for o in world.scenario.obstacles]).reshape(-1, 4)
        self._unseen = np.array([o.box for o in world.scenario.obstacles
                                 if not o.visible]).reshape(-1, 4)
        self._omniscient: Costmap | None = None
        self._reachable: dict[tuple[int, tuple[int, int]], bool] = {}

    def components(self) -> frozenset[str]:
        world, nav = self.world, self.world.nav
        if nav.done:
            return frozenset()
        pose = world.sim.pose
        active = set()
        radius = world.robot_spec.radius + BLOCK_MARGIN
        blocked = nav.path is None or _crosses(nav.path, self._boxes, radius)
        if blocked:
            active.add("NNP")
            if not self._goal_reachable(pose):
                active.add("NNA")
        if world.motor < 1.0:
            active.add("HP")
        if len(self._unseen) and _distance_to_boxes(pose[:2], self._unseen).min() <= \
                UNSEEN_RANGE + world.robot_spec.radius:
            active.add("PP")
        if nav.route is not None and nav.path is not None and nav.route is not nav.path:
            active.add("WD")
        distance, heading = world.localization_error()
        if distance > LOST_DISTANCE or heading > LOST_HEADING:
            active.add("LST")
        if not blocked and "HP" not in active and self._stuck():
            active.add("RT")
        return frozenset(active)

    def _stuck(self) -> bool:
        world = self.world
        behavior = world.behavior
        log = world.log
        if behavior is None or behavior.action != "FP" or not log.t:
            return False
        since = world.time - STUCK_TIME
        if log.t[0] > since:
            return False
        i = int(np.searchsorted(log.t, since))
        recent = np.array(log.truth[i:])[:, :2]
        return bool(np.hypot(*(recent - recent[-1]).T).max() <= STUCK_RADIUS)

    def _goal_reachable(self, pose: np.ndarray) -> bool:
        world = self.world
        goal = world.nav.goal
        if goal is None:
            return True
        if self._omniscient is None:
            self._omniscient = Costmap(world.scenario.floor, CostmapSpec(),
                                       world.robot_spec.radius)
            blocked = np.zeros(self._omniscient.shape, dtype=bool)
            for x0, y0, x1, y1 in self._boxes:
                blocked |= self._omniscient.box(x0, y0, x1, y1)
            self._omniscient.mark(blocked)
        cell = self._omniscient.cell_of(float(pose[0]), float(pose[1]))
        key = (world.nav.index, cell)
        if key not in self._reachable:
            path, _ = self._omniscient.plan((float(pose[0]), float(pose[1])), goal)
            self._reachable[key] = path is not None
        return self._reachable[key]


def _distance_to_boxes(point: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    dx = np.maximum(np.maximum(boxes[:, 0] - point[0], point[0] - boxes[:, 2]), 0.0)
    dy = np.maximum(np.maximum(boxes[:, 1] - point[1], point[1] - boxes[:, 3]), 0.0)
    return np.hypot(dx, dy)


def _crosses(path: np.ndarray, boxes: np.ndarray, margin: float) -> bool:
    """Whether any of the path's points (densified to 5 cm) lies within ``margin`` of a box."""
    if not len(boxes) or len(path) == 0:
        return False
    points = np.concatenate([path[:1], _densified(path, 0.05)])
    x, y = points[:, 0:1], points[:, 1:2]
    inside = ((x >= boxes[:, 0] - margin) & (x <= boxes[:, 2] + margin)
              & (y >= boxes[:, 1] - margin) & (y <= boxes[:, 3] + margin))
    return bool(inside.any())


def _densified(path: np.ndarray, spacing: float) -> np.ndarray:
    """Each segment ``a -> b`` of ``path`` as its ``n = ceil(length / spacing)`` (at least 1)
    points ``a + (b - a) * k / n``, ``k = 1..n``, all segments at once."""
    a, b = path[:-1], path[1:]
    steps = np.hypot(*np.diff(path, axis=0).T)
    counts = np.maximum(1, np.ceil(steps / spacing)).astype(np.int64)
    segment = np.repeat(np.arange(len(a)), counts)
    k = np.arange(1, len(segment) + 1) - np.repeat(np.cumsum(counts) - counts, counts)
    return a[segment] + (b - a)[segment] * (k / counts[segment])[:, None]
