"""The figure of a bench run: where the robot went and why, and what the supervisor believed.

Left, the floor with the robot's true path (and its estimate where they part), the obstacles
(dashed: invisible to the lidar), and each recovery action and symptom where it happened. Right,
each state component's probability after every supervision step, the observations underneath.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from vigia.plots import PALETTE, save_figure
from vigia.plots.replay import belief_panels, recovery_markers

if TYPE_CHECKING:
    from vigia.bench.runner import BenchRun


def _pose_at(t: np.ndarray, poses: np.ndarray, when: float) -> np.ndarray:
    return poses[min(int(np.searchsorted(t, when)), len(poses) - 1)]


def _broken(poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """x and y of a trajectory with a gap wherever it jumps (a kidnap, a relocalization)."""
    jumps = np.flatnonzero(np.hypot(*np.diff(poses[:, :2], axis=0).T) > 0.5) + 1
    xy = np.insert(poses[:, :2], jumps, np.nan, axis=0)
    return xy[:, 0], xy[:, 1]


def plot_run(run: BenchRun, path: str | Path) -> Path:
    """Write the run's figure as a PNG to ``path``; returns the path."""
    scenario, log, steps = run.scenario, run.world.log, run.result.steps
    floor = scenario.floor
    fig = Figure(figsize=(15, 6.2), layout="constrained")
    grid = fig.add_gridspec(2, 2, width_ratios=(1.25, 1), height_ratios=(3, 1))
    ax = fig.add_subplot(grid[:, 0])
    ax.imshow(floor.walls, origin="lower", cmap="Greys", vmin=0, vmax=1.6,
              extent=(0, floor.width, 0, floor.height), interpolation="nearest")
    for i, ob in enumerate(scenario.obstacles):  # where each is at the end (moved: from where)
        if not np.allclose(run.world.sim.obstacle_box(i), ob.box):
            x0, y0, x1, y1 = ob.box
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, facecolor="none",
                                   edgecolor="saddlebrown", linestyle=":", linewidth=1))
        if not run.world.sim.obstacle_present(i):
            continue
        x0, y0, x1, y1 = run.world.sim.obstacle_box(i)
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, facecolor="peru" if ob.visible
                               else "none", edgecolor="saddlebrown", hatch=None if ob.visible
                               else "//", linestyle="-" if ob.visible else "--", linewidth=1.5))
    t = np.array(log.t)
    truth, estimate = np.array(log.truth), np.array(log.estimate)
    if len(t):
        ax.plot(*_broken(estimate), color=PALETTE[4], lw=1, ls="--", label="estimated path")
        ax.plot(*_broken(truth), color=PALETTE[0], lw=1.8, label="true path")
    sx, sy, _ = scenario.start
    ax.plot(sx, sy, "o", color=PALETTE[0], ms=9, label="start")
    for name in scenario.goals:
        gx, gy = floor.place(name)
        ax.plot(gx, gy, "*", color="gold", mec="black", ms=16)
        ax.annotate(name, (gx, gy), xytext=(5, 5), textcoords="offset points")
    recovery_markers(ax, [(action, pose[0], pose[1]) for _, action, pose in log.actions])
    fired = [(s.t, s.component) for step in steps for s in step.symptoms]
    if fired and len(t):
        at = np.array([_pose_at(t, truth, when) for when, _ in fired])
        ax.plot(at[:, 0], at[:, 1], "x", color="crimson", ms=6, label="symptom fired")
    for _, what, pose in log.events:
        ax.annotate(what, (pose[0], pose[1]), xytext=(-10, 12), textcoords="offset points",
                    fontsize=8, color="dimgray")
    ax.set_xlim(0, floor.width)
    ax.set_ylim(0, floor.height)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{scenario.name} (seed {run.seed}): {run.ending} in {run.duration:.0f} s")
    ax.legend(loc="lower right", fontsize=8)

    belief_panels(fig.add_subplot(grid[0, 1]), fig.add_subplot(grid[1, 1]), steps)
    return save_figure(fig, path, dpi=110)
