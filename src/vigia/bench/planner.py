"""The global planner: A* over the floor's grid, with a cost that keeps the robot off the walls.

It plans on the map the robot was given (the floor's walls) plus what New Path marked blocked;
obstacles that are not on the map are the reactive controller's business, as in Nav2 where the
planner runs on the static layer and the controller meets what the lidar sees.
"""

from __future__ import annotations

import heapq
import math

import numpy as np
from scipy.ndimage import binary_dilation, distance_transform_edt

from vigia.bench.floor import Floor

#: 8-connected moves (row, col, length in cells).
_MOVES = [(dr, dc, math.hypot(dr, dc)) for dr in (-1, 0, 1) for dc in (-1, 0, 1) if dr or dc]


class GridPlanner:
    """A* on a grid ``refine`` times finer than the floor's, walls inflated by the robot radius.

    A cell closer to a wall than ``radius`` is lethal; between ``radius`` and ``radius +
    clearance`` it costs up to ``1 + proximity_cost`` times its length, so paths keep to the middle
    of corridors and doors. :meth:`mark_blocked` adds lethal discs (what New Path met).
    """

    def __init__(self, floor: Floor, *, radius: float, clearance: float = 0.5,
                 proximity_cost: float = 4.0, refine: int = 2) -> None:
        self.floor = floor
        self.resolution = floor.cell / refine
        walls = np.repeat(np.repeat(floor.walls, refine, axis=0), refine, axis=1)
        distance = distance_transform_edt(~walls) * self.resolution - self.resolution / 2
        self._static_lethal = distance < radius
        closeness = np.clip((radius + clearance - distance) / clearance, 0.0, 1.0)
        self._cost = 1.0 + proximity_cost * closeness
        self._lethal = self._static_lethal.copy()
        self.marks: list[tuple[float, float, float]] = []

    @property
    def shape(self) -> tuple[int, int]:
        return self._lethal.shape  # type: ignore[return-value]

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        rows, cols = self.shape
        return (min(max(int(y / self.resolution), 0), rows - 1),
                min(max(int(x / self.resolution), 0), cols - 1))

    def point_of(self, row: int, col: int) -> tuple[float, float]:
        return ((col + 0.5) * self.resolution, (row + 0.5) * self.resolution)

    def mark_blocked(self, x: float, y: float, radius: float) -> None:
        """Make the disc of ``radius`` around ``(x, y)`` lethal until :meth:`clear_marks`."""
        self.mark_points(np.array([[x, y]]), radius)
        self.marks.append((x, y, radius))

    def mark_points(self, points: np.ndarray, radius: float) -> None:
        """Make everything within ``radius`` of the points ``(N, 2)`` lethal (an obstacle
        layer: what the lidar saw, inflated) until :meth:`clear_marks`."""
        if len(points) == 0:
            return
        rows, cols = self.shape
        seen = np.zeros(self.shape, dtype=bool)
        r = np.clip((points[:, 1] / self.resolution).astype(int), 0, rows - 1)
        c = np.clip((points[:, 0] / self.resolution).astype(int), 0, cols - 1)
        seen[r, c] = True
        reach = math.ceil(radius / self.resolution)
        dr, dc = np.mgrid[-reach:reach + 1, -reach:reach + 1]
        disc = (dr**2 + dc**2) * self.resolution**2 <= radius**2
        self._lethal |= binary_dilation(seen, structure=disc)

    def clear_marks(self) -> None:
        self._lethal = self._static_lethal.copy()
        self.marks.clear()

    def is_free(self, x: float, y: float) -> bool:
        return not self._lethal[self.cell_of(x, y)]

    def plan(self, start: tuple[float, float], goal: tuple[float, float]) -> np.ndarray | None:
        """Waypoints ``(N, 2)`` in metres from ``start`` to ``goal``, or None when none exists.

        A start inside the inflated walls (the robot pressed against one) leaves from the
        nearest free cell; a goal inside them has no path.
        """
        goal_cell = self.cell_of(*goal)
        if self._lethal[goal_cell]:
            return None
        start_cell = self._nearest_free(self.cell_of(*start))
        if start_cell is None:
            return None
        cells = self._astar(start_cell, goal_cell)
        if cells is None:
            return None
        points = np.array([self.point_of(r, c) for r, c in cells], dtype=np.float64)
        points[0], points[-1] = start, goal
        return points

    def _nearest_free(self, cell: tuple[int, int]) -> tuple[int, int] | None:
        if not self._lethal[cell]:
            return cell
        free = np.argwhere(~self._lethal)
        if free.size == 0:
            return None
        nearest = free[np.argmin(((free - np.array(cell)) ** 2).sum(axis=1))]
        return int(nearest[0]), int(nearest[1])

    def _astar(self, start: tuple[int, int], goal: tuple[int, int]) -> list[tuple[int, int]] | None:
        rows, cols = self.shape
        lethal, cost = self._lethal, self._cost

        def heuristic(cell: tuple[int, int]) -> float:  # octile distance: admissible, cost >= 1
            dr, dc = abs(cell[0] - goal[0]), abs(cell[1] - goal[1])
            return max(dr, dc) + (math.sqrt(2) - 1) * min(dr, dc)

        best = {start: 0.0}
        parent: dict[tuple[int, int], tuple[int, int]] = {}
        frontier = [(heuristic(start), 0.0, start)]
        while frontier:
            _, g, cell = heapq.heappop(frontier)
            if cell == goal:
                path = [cell]
                while path[-1] in parent:
                    path.append(parent[path[-1]])
                return path[::-1]
            if g > best[cell]:
                continue
            r, c = cell
            for dr, dc, length in _MOVES:
                nr, nc = r + dr, c + dc
                if not (0 <= nr < rows and 0 <= nc < cols) or lethal[nr, nc]:
                    continue
                if dr and dc and (lethal[r, nc] or lethal[nr, c]):
                    continue  # no cutting corners
                ng = g + length * 0.5 * (cost[r, c] + cost[nr, nc])
                if ng < best.get((nr, nc), math.inf):
                    best[(nr, nc)] = ng
                    parent[(nr, nc)] = cell
                    heapq.heappush(frontier, (ng + heuristic((nr, nc)), ng, (nr, nc)))
        return None
