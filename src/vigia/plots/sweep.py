"""The tornado of a one-at-a-time sweep: which numbers move the result most.

One horizontal bar per number, from the metric at its low end to the metric at its high end,
around the model's own result; the widest first, at most ``top`` of them.
"""

from __future__ import annotations

from pathlib import Path

from vigia.plots import PALETTE, new_figure, save_figure
from vigia.sweep import SweepResult


def plot_tornado(result: SweepResult, path: str | Path, top: int = 20) -> Path:
    """Draw ``result``'s tornado (a one-at-a-time sweep) as a PNG at ``path``."""
    bars = result.tornado()[:top]
    base = result.means()[0]
    metric = result.metric
    fig, ax = new_figure(8.0, max(2.5, 0.32 * len(bars) + 1.4))
    center = base[metric] if isinstance(base, dict) else 0.0
    for i, b in enumerate(reversed(bars)):
        ax.barh(i, b.low - center, left=center, color=PALETTE[0], height=0.6,
                label="low end" if i == 0 else None)
        ax.barh(i, b.high - center, left=center, color=PALETTE[1], height=0.6,
                label="high end" if i == 0 else None)
    ax.set_yticks(range(len(bars)),
                  [f"{b.name}  ({b.low_value:.3g} .. {b.high_value:.3g})"
                   for b in reversed(bars)], fontsize=7)
    ax.axvline(center, color="#333333", linewidth=0.8)
    ax.set_xlabel(f"{metric} (the model as it is: {center:.4g})")
    ax.set_title(f"{Path(result.spec.source).name}: each number at its two ends, the others "
                 "as they are", fontsize=9)
    if bars:
        ax.legend(fontsize=7, loc="lower right")
    return save_figure(fig, path)
