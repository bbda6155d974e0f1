"""The global costmap and its planner, as Nav2 configures them by default.

Nav2's ``global_costmap`` (``nav2_bringup/params/nav2_params.yaml``, ``global_costmap.
global_costmap.ros__parameters``) has three layers, ``plugins: ["static_layer", "obstacle_layer",
"inflation_layer"]``, updated at ``update_frequency: 1.0``:

- **static**: the floor's walls (``nav2_costmap_2d::StaticLayer``);
- **obstacle**: the lidar's hits within ``obstacle_max_range: 2.5`` m of the sensor marked
  lethal, and the cells along each beam up to ``raytrace_max_range: 3.0`` m cleared (``marking:
  True``, ``clearing: True``); a beam with no return neither marks nor clears (a ``LaserScan``
  reading at ``range_max`` is dropped by the projection, ``inf_is_valid`` being false);
- **inflation**: ``inflation_radius: 0.7``, ``cost_scaling_factor: 3.0``; a cell within the
  robot's radius of an obstacle is ``INSCRIBED_INFLATED_OBSTACLE`` (253), beyond it the cost falls
  as ``252 * exp(-cost_scaling_factor * (d - inscribed_radius))``
  (``nav2_costmap_2d/include/nav2_costmap_2d/inflation_layer.hpp``, ``computeCost``).

The bench adds a **marks** layer, where New Path puts what blocked the robot (a keepout mask,
kept until the task ends or the costmap is cleared entirely; raytracing does not clear it: it is
there for blockages the lidar cannot see).

The planner is A* on the costmap (Nav2's default ``GridBased`` planner is NavFn; with
``use_astar: false`` it runs Dijkstra, which finds a path of the same cost). A cell costs, per unit
of length, NavFn's ``COST_NEUTRAL + COST_FACTOR * cost`` (50 and 0.8,
``nav2_navfn_planner/include/nav2_navfn_planner/navfn.hpp``) over ``COST_NEUTRAL``; lethal and
inscribed cells are impassable. A goal in an impassable cell takes the nearest passable cell
within ``tolerance: 0.5`` m (``planner_server.GridBased.tolerance``). Resolution: Nav2's default
is 0.05 m; the bench's is 0.1 m (four times fewer cells to plan over at 1 Hz; robot and doors are
several cells wide at either).

Everything is vectorized numpy, and the search is compiled with numba: the bench replans once a
second in thousands of runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.ndimage import distance_transform_edt

from vigia.bench.floor import Floor

#: Nav2's cost values (``nav2_costmap_2d/include/nav2_costmap_2d/cost_values.hpp``).
LETHAL, INSCRIBED = 254, 253
#: NavFn's translation of a cost into a step cost (``navfn.hpp``).
COST_NEUTRAL, COST_FACTOR = 50.0, 0.8


@dataclass(frozen=True)
class CostmapSpec:
    """The global costmap's parameters; each default is Nav2's (see the module's docstring) but
    ``resolution``."""

    resolution: float = 0.1
    obstacle_max_range: float = 2.5
    raytrace_max_range: float = 3.0
    inflation_radius: float = 0.7
    cost_scaling_factor: float = 3.0
    #: How often the costmap folds in the latest scan, Hz.
    update_frequency: float = 1.0
    #: The planner's goal tolerance, m.
    tolerance: float = 0.5


class Costmap:
    """Static, obstacle, marks and inflation layers on one grid; ``cost`` is the master grid."""

    def __init__(self, floor: Floor, spec: CostmapSpec, robot_radius: float) -> None:
        self.spec, self.robot_radius = spec, robot_radius
        res = spec.resolution
        self.resolution = res
        rows, cols = max(1, round(floor.height / res)), max(1, round(floor.width / res))
        # a costmap cell is wall when the floor cell under its centre is
        r = np.minimum(((np.arange(rows) + 0.5) * res / floor.cell).astype(int),
                       floor.walls.shape[0] - 1)
        c = np.minimum(((np.arange(cols) + 0.5) * res / floor.cell).astype(int),
                       floor.walls.shape[1] - 1)
        self.static = floor.walls[np.ix_(r, c)]
        self.obstacles = np.zeros_like(self.static)
        self.marks = np.zeros_like(self.static)
        self._steps = np.arange(0.0, spec.raytrace_max_range, res / 2)
        #: Each cell's distance to the nearest wall, m.
        self.wall_distance = distance_transform_edt(~self.static) * res
        self._static_cost = self._inflation(self.wall_distance)
        reach = math.ceil(spec.inflation_radius / res)
        dr, dc = np.mgrid[-reach:reach + 1, -reach:reach + 1]
        self._kernel = self._inflation(np.hypot(dr, dc) * res)
        #: Step cost per unit length of each cost value (NavFn's), impassable from INSCRIBED.
        self._lut = 1.0 + COST_FACTOR * np.arange(256.0) / COST_NEUTRAL
        self._lut[INSCRIBED:] = np.inf
        self._inflate()

    @property
    def shape(self) -> tuple[int, int]:
        return self.static.shape  # type: ignore[return-value]

    def cells(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Row and column ``(N,)`` of map points ``(N, 2)``, clipped to the grid."""
        rows, cols = self.shape
        return (np.clip((points[:, 1] / self.resolution).astype(int), 0, rows - 1),
                np.clip((points[:, 0] / self.resolution).astype(int), 0, cols - 1))

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        r, c = self.cells(np.array([[x, y]]))
        return int(r[0]), int(c[0])

    def point_of(self, row: int, col: int) -> tuple[float, float]:
        return ((col + 0.5) * self.resolution, (row + 0.5) * self.resolution)

    def off_walls(self, points: np.ndarray, margin: float) -> np.ndarray:
        """Which of the map points ``(N, 2)`` are farther than ``margin`` from every wall (what
        the lidar sees that is not on the map)."""
        r, c = self.cells(points)
        return self.wall_distance[r, c] > margin

    def passable(self, x: float, y: float) -> bool:
        return bool(self.cost[self.cell_of(x, y)] < INSCRIBED)

    # -- layers -----------------------------------------------------------------------------

    def observe(self, origin: np.ndarray, hits: np.ndarray) -> None:
        """Fold one scan into the obstacle layer: ``origin`` is the sensor's map position,
        ``hits`` ``(N, 2)`` the returns in the map frame. Clears along each beam (raytracing,
        up to ``raytrace_max_range``), then marks the hits within ``obstacle_max_range``."""
        spec = self.spec
        if len(hits):
            offset = hits - origin[:2]
            length = np.hypot(*offset.T)
            unit = offset / np.maximum(length, 1e-9)[:, None]
            reach = np.minimum(length - self.resolution, spec.raytrace_max_range)
            along = self._steps[None, :] <= reach[:, None]
            free = origin[:2] + unit[:, None, :] * self._steps[None, :, None]
            before = self.obstacles.copy()
            r, c = self.cells(free[along])
            self.obstacles[r, c] = False
            r, c = self.cells(hits[length <= spec.obstacle_max_range])
            self.obstacles[r, c] = True
            if not np.array_equal(before, self.obstacles):
                self._inflate()

    def mark(self, mask: np.ndarray) -> None:
        """Add the cells of ``mask`` (the costmap's shape) to the marks layer."""
        self.marks |= mask
        self._inflate()

    def set_marks(self, marks: np.ndarray) -> None:
        """Put the marks layer back to ``marks`` (a mark that must not stay)."""
        self.marks = marks.copy()
        self._inflate()

    def box(self, x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
        """The cells whose centres lie in the box ``(x0, y0, x1, y1)``, as a mask."""
        rows, cols = self.shape
        yy = (np.arange(rows) + 0.5) * self.resolution
        xx = (np.arange(cols) + 0.5) * self.resolution
        return (((yy >= y0) & (yy <= y1))[:, None] & ((xx >= x0) & (xx <= x1))[None, :])

    def band(self, where: tuple[float, float], direction: float, depth: float,
             span: float) -> np.ndarray:
        """A mask across the free space at ``where``: ``depth`` m deep along ``direction``
        (radians), reaching sideways to the first static wall or ``span`` m, each side."""
        res = self.resolution
        ux, uy = math.cos(direction), math.sin(direction)
        steps = np.arange(0.0, span + res / 4, res / 2)
        reach = []
        for side in (1.0, -1.0):
            line = np.column_stack((where[0] - side * uy * steps, where[1] + side * ux * steps))
            r, c = self.cells(line)
            wall = np.flatnonzero(self.static[r, c])
            reach.append(steps[wall[0]] if wall.size else span)
        rows, cols = self.shape
        yy, xx = np.mgrid[0:rows, 0:cols]
        dx, dy = (xx + 0.5) * res - where[0], (yy + 0.5) * res - where[1]
        along, across = dx * ux + dy * uy, -dx * uy + dy * ux
        return ((np.abs(along) <= depth / 2) & (across <= reach[0]) & (across >= -reach[1])
                & ~self.static)

    def clear(self) -> None:
        """Nav2's ``clear_entirely_global_costmap``: every layer but the static one reset."""
        self.obstacles[:] = False
        self.marks[:] = False
        self._inflate()

    def clear_obstacles(self) -> None:
        """Forget what the lidar marked (after a relocalization: marked from a wrong pose)."""
        self.obstacles[:] = False
        self._inflate()

    def _inflate(self) -> None:
        """The master grid: the static layer's inflation (computed once) and each dynamic
        cell's inflation kernel stamped on it, the highest cost winning (the cost falls with
        the distance, so that is the cost of the nearest obstacle, as Nav2 computes it)."""
        dynamic = self.obstacles | self.marks
        cost = self._static_cost.copy()
        r, c = np.nonzero(dynamic & ~self.static)
        if r.size:
            _stamp(cost, r, c, self._kernel)
        self.cost = cost
        self._step_cost = self._lut[cost]

    def _inflation(self, distance: np.ndarray) -> np.ndarray:
        """Nav2's ``computeCost`` of a distance (m) to the nearest obstacle."""
        spec = self.spec
        cost = (INSCRIBED - 1) * np.exp(-spec.cost_scaling_factor
                                        * (distance - self.robot_radius))
        cost[distance > spec.inflation_radius] = 0.0
        cost[distance <= self.robot_radius] = INSCRIBED
        cost[distance == 0.0] = LETHAL
        return cost.astype(np.uint8)

    # -- planning ---------------------------------------------------------------------------

    def plan(self, start: tuple[float, float], goal: tuple[float, float]
             ) -> tuple[np.ndarray | None, str]:
        """A path ``(N, 2)`` from ``start`` to ``goal`` and ``""``, or ``None`` and why not
        (Nav2's ComputePathToPose error names: ``START_OCCUPIED``, ``GOAL_OCCUPIED``,
        ``NO_VALID_PATH``).

        A start in an impassable cell (the robot pressed against an obstacle) leaves from the
        nearest passable cell within the tolerance, as a goal does."""
        start_cell = self._nearest_passable(self.cell_of(*start))
        if start_cell is None:
            return None, "START_OCCUPIED"
        goal_cell = self._nearest_passable(self.cell_of(*goal))
        if goal_cell is None:
            return None, "GOAL_OCCUPIED"
        cells = _astar(self._step_cost, start_cell[0], start_cell[1], goal_cell[0],
                       goal_cell[1])
        if len(cells) == 0:
            return None, "NO_VALID_PATH"
        points = (cells[:, ::-1].astype(np.float64) + 0.5) * self.resolution
        points[0] = start
        if self.cell_of(*goal) == goal_cell:
            points[-1] = goal
        return points, ""

    def _nearest_passable(self, cell: tuple[int, int]) -> tuple[int, int] | None:
        if np.isfinite(self._step_cost[cell]):
            return cell
        reach = math.ceil(self.spec.tolerance / self.resolution)
        r0, c0 = max(cell[0] - reach, 0), max(cell[1] - reach, 0)
        window = self._step_cost[r0:cell[0] + reach + 1, c0:cell[1] + reach + 1]
        rr, cc = np.nonzero(np.isfinite(window))
        if rr.size == 0:
            return None
        d2 = (rr + r0 - cell[0]) ** 2 + (cc + c0 - cell[1]) ** 2
        best = int(np.argmin(d2))
        if d2[best] > reach**2:
            return None
        return int(rr[best] + r0), int(cc[best] + c0)


@njit(cache=True)
def _stamp(cost: np.ndarray, rows: np.ndarray, cols: np.ndarray,
           kernel: np.ndarray) -> None:  # pragma: no cover
    """Raise ``cost`` to ``kernel`` centred on each cell ``(rows[i], cols[i])``."""
    height, width = cost.shape
    reach = kernel.shape[0] // 2
    for i in range(rows.size):
        for dr in range(-reach, reach + 1):
            r = rows[i] + dr
            if r < 0 or r >= height:
                continue
            for dc in range(-reach, reach + 1):
                c = cols[i] + dc
                if 0 <= c < width and kernel[dr + reach, dc + reach] > cost[r, c]:
                    cost[r, c] = kernel[dr + reach, dc + reach]


@njit(cache=True)
def _astar(step: np.ndarray, sr: int, sc: int, gr: int, gc: int) -> np.ndarray:  # pragma: no cover
    """A* over an 8-connected grid whose cells cost ``step`` per unit length (``inf``:
    impassable), no corner cutting; the cells ``(N, 2)`` from start to goal, empty when none."""
    rows, cols = step.shape
    n = rows * cols
    g = np.full(n, np.inf)
    parent = np.full(n, -1, dtype=np.int64)
    closed = np.zeros(n, dtype=np.bool_)
    heap_key = np.empty(8 * n + 8)
    heap_val = np.empty(8 * n + 8, dtype=np.int64)
    size = 0
    start, goal = sr * cols + sc, gr * cols + gc
    g[start] = 0.0
    diag = math.sqrt(2.0)

    def h(cell: int) -> float:
        dr, dc = abs(cell // cols - gr), abs(cell % cols - gc)
        return max(dr, dc) + (diag - 1.0) * min(dr, dc)

    heap_key[0], heap_val[0], size = h(start), start, 1
    found = False
    while size > 0:
        cell = heap_val[0]
        size -= 1
        key, val = heap_key[size], heap_val[size]
        i = 0
        while True:  # sift the last element down from the root
            child = 2 * i + 1
            if child >= size:
                break
            if child + 1 < size and heap_key[child + 1] < heap_key[child]:
                child += 1
            if heap_key[child] >= key:
                break
            heap_key[i], heap_val[i] = heap_key[child], heap_val[child]
            i = child
        if size > 0:
            heap_key[i], heap_val[i] = key, val
        if closed[cell]:
            continue
        closed[cell] = True
        if cell == goal:
            found = True
            break
        r, c = cell // cols, cell % cols
        for dr in range(-1, 2):
            for dc in range(-1, 2):
                if dr == 0 and dc == 0:
                    continue
                nr, nc = r + dr, c + dc
                if nr < 0 or nr >= rows or nc < 0 or nc >= cols:
                    continue
                if not math.isfinite(step[nr, nc]):
                    continue
                if dr != 0 and dc != 0 and (not math.isfinite(step[r, nc])
                                            or not math.isfinite(step[nr, c])):
                    continue
                nxt = nr * cols + nc
                if closed[nxt]:
                    continue
                length = diag if dr != 0 and dc != 0 else 1.0
                ng = g[cell] + length * 0.5 * (step[r, c] + step[nr, nc])
                if ng < g[nxt]:
                    g[nxt] = ng
                    parent[nxt] = cell
                    key = ng + h(nxt)
                    j = size  # sift up
                    size += 1
                    while j > 0:
                        up = (j - 1) // 2
                        if heap_key[up] <= key:
                            break
                        heap_key[j], heap_val[j] = heap_key[up], heap_val[up]
                        j = up
                    heap_key[j], heap_val[j] = key, nxt
    if not found:
        return np.empty((0, 2), dtype=np.int64)
    count, cell = 1, goal
    while cell != start:
        cell = parent[cell]
        count += 1
    out = np.empty((count, 2), dtype=np.int64)
    cell = goal
    for k in range(count - 1, -1, -1):
        out[k, 0], out[k, 1] = cell // cols, cell % cols
        if k > 0:
            cell = parent[cell]
    return out
