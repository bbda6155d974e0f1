"""The chart of :func:`vigia.sim.evaluate`, in the style of the paper's Figure 3.

One group of bars per strategy, one bar per start (nominal, random), each with its 95%
confidence interval; the chosen K of a dual-mode strategy is written under its name.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from vigia.plots import PALETTE, new_figure, save_figure
from vigia.sim.evaluation import Evaluation


def plot_evaluation(evaluation: Evaluation, path: str | Path) -> Path:
    """Draw ``evaluation`` as grouped bars with error bars and write it as a PNG at ``path``."""
    strategies = list(dict.fromkeys(r.strategy for r in evaluation.results))
    starts = list(dict.fromkeys(r.start for r in evaluation.results))
    by = {(r.strategy, r.start): r for r in evaluation.results}
    fig, ax = new_figure(max(6.0, 0.75 * len(strategies) + 2.0), 4.8)
    width = 0.8 / len(starts)
    x = np.arange(len(strategies))
    for i, start in enumerate(starts):
        rows = [by[(s, start)] for s in strategies]
        means = [r.mean for r in rows]
        errors = [r.ci95 or 0.0 for r in rows]
        ax.bar(x + (i - (len(starts) - 1) / 2) * width, means, width, yerr=errors, capsize=3,
               color=PALETTE[i % len(PALETTE)], label=f"start {start}",
               error_kw={"elinewidth": 1.0, "ecolor": "#333333"})
    labels = []
    for s in strategies:
        ks = [by[(s, start)].K for start in starts]
        labels.append(s if all(k is None for k in ks)
                      else s + "\nK " + "/".join("-" if k is None else f"{k:g}" for k in ks))
    ax.set_xticks(x, labels, rotation=0, fontsize=8)
    ax.axhline(0.0, color="#333333", linewidth=0.8)
    ax.set_ylabel(f"mean discounted reward (discount {evaluation.discount:g})")
    ax.set_title(f"{Path(evaluation.model).name}: {evaluation.episodes:,} episodes per bar, "
                 f"seed {evaluation.seed}, 95% CI", fontsize=10)
    ax.legend(loc="best")
    return save_figure(fig, path)
