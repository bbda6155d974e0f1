"""Figures (matplotlib, drawn off-screen): one look for every figure vigia makes.

:func:`new_figure` gives a figure and axes in vigia's style; :func:`save_figure` writes a PNG,
making the folder, and closes the figure so long runs do not pile figures up.
"""

from __future__ import annotations

from pathlib import Path

from vigia.extras import require

require("plot", "matplotlib").use("Agg")

import matplotlib.pyplot as plt  # noqa: E402 - after the backend is chosen
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

#: Colours of the series of a figure, in order (colour-blind safe, Okabe-Ito).
PALETTE = ("#0072B2", "#E69F00", "#009E73", "#CC79A7", "#56B4E9", "#D55E00", "#F0E442")


def new_figure(width: float = 8.0, height: float = 4.5) -> tuple[Figure, Axes]:
    """A figure of ``width`` x ``height`` inches with one axes: no top or right spine, a light
    horizontal grid behind the data."""
    fig, ax = plt.subplots(figsize=(width, height), layout="constrained")
    ax.spines[["top", "right"]].set_visible(False)
    ax.grid(True, axis="y", alpha=0.3)
    ax.set_axisbelow(True)
    return fig, ax


def save_figure(fig: Figure, path: str | Path, dpi: int = 150) -> Path:
    """Write ``fig`` as a PNG at ``path`` (folders made as needed) and close it."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


__all__ = ["PALETTE", "new_figure", "save_figure"]
