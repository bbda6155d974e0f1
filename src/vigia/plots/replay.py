"""The figure of a replayed recording: where the robot went, where the monitors fired, what the
supervisor recommended, and what it believed.

Left, the robot's estimated path (all a recording has: no map, no truth) with each symptom and
each recommended recovery where it happened. Right, each state component's probability after
every supervision step, recoveries shaded, and the observation components underneath.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from vigia.plots import PALETTE, save_figure

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from vigia.supervisor import RunResult, StepRecord

RECOVERY_COLORS = {"NP": PALETTE[2], "RL": PALETTE[3], "GO": PALETTE[1], "MA": PALETTE[5],
                   "SH": "crimson", "GU": "black"}
#: The symptoms' rows, bottom up; a symptom of another model gets a row above them.
OBSERVATIONS = ("EPS", "EPM", "LD", "SD", "NVP", "BO", "ALT")


def plot_replay(result: RunResult, path: str | Path, title: str) -> Path:
    """Write the figure of ``result`` (a supervised run over recorded telemetry) to ``path``."""
    import matplotlib.pyplot as plt

    steps = result.steps
    fig = plt.figure(figsize=(14, 6), layout="constrained")
    grid = fig.add_gridspec(2, 2, width_ratios=(1, 1.2), height_ratios=(3, 1))
    ax = fig.add_subplot(grid[:, 0])
    samples = [s for step in steps for s in step.samples if s.is_finite(("t", "x", "y"))]
    if samples:
        t = np.array([s.t for s in samples])
        xy = np.array([[s.x, s.y] for s in samples])
        ax.plot(xy[:, 0], xy[:, 1], color=PALETTE[0], lw=1.6, label="estimated path")
        ax.plot(*xy[0], "o", color=PALETTE[0], ms=8, label="start")

        def at(when: float) -> np.ndarray:
            return xy[min(int(np.searchsorted(t, when)), len(xy) - 1)]

        fired = np.array([at(y.t) for step in steps for y in step.symptoms]).reshape(-1, 2)
        if len(fired):
            ax.plot(fired[:, 0], fired[:, 1], "x", color="crimson", ms=6, label="symptom")
        recovery_markers(ax, [(step.action, *at(step.t_start)) for step in steps])
        ax.legend(loc="best", fontsize=8)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title)

    belief_panels(fig.add_subplot(grid[0, 1]), fig.add_subplot(grid[1, 1]), steps)
    return save_figure(fig, path, dpi=110)


def recovery_markers(ax: Axes, actions: Sequence[tuple[str, float, float]]) -> None:
    """A square and a label where each recovery ``(action, x, y)`` started; others are skipped."""
    recoveries = [a for a in actions if a[0] in RECOVERY_COLORS]
    for k, (action, x, y) in enumerate(recoveries):  # labels stacked: they happen in one place
        ax.plot(x, y, "s", color=RECOVERY_COLORS[action], ms=8)
        ax.annotate(action, (x, y), xytext=(6, -14 - 11 * (k % 4)),
                    textcoords="offset points", color=RECOVERY_COLORS[action], fontweight="bold")


def belief_panels(belief: Axes, observed: Axes, steps: Sequence[StepRecord]) -> None:
    """Each component's probability after every step, recoveries shaded, on ``belief``; the
    observation components of each step on ``observed`` (which shares the time axis)."""
    observed.sharex(belief)
    seen = {name for s in steps for name in s.observation.split("_")} - {"none"}
    rows = (*OBSERVATIONS, *sorted(seen - set(OBSERVATIONS)))
    if steps:
        ends = np.array([s.t_end for s in steps])
        for k, component in enumerate(steps[0].marginals):
            belief.step(ends, [s.marginals[component] for s in steps], where="post",
                        label=component, lw=1.6, color=PALETTE[k % len(PALETTE)])
        for s in steps:
            if s.action in RECOVERY_COLORS:
                belief.axvspan(s.t_start, s.t_end, color=RECOVERY_COLORS[s.action], alpha=0.18)
        for row, name in enumerate(rows):
            when = [s.t_end for s in steps if name in s.observation.split("_")]
            observed.plot(when, [row] * len(when), "|", ms=10, mew=2, color="crimson")
    belief.set_ylim(-0.02, 1.02)
    belief.set_ylabel("P(component)")
    belief.legend(loc="upper left", ncol=4, fontsize=8)
    belief.set_title("belief over the exception components (recoveries shaded)")
    observed.set_yticks(range(len(rows)), rows)
    observed.set_ylim(-0.5, len(rows) - 0.5)
    observed.set_xlabel("time (s)")
