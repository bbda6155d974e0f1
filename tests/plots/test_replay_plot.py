"""The run figure's symptom rows: every symptom a step observed has a row and its marks."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

pytest.importorskip("matplotlib")

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from vigia.plots.replay import OBSERVATIONS, belief_panels


def test_every_observed_symptom_has_a_row_with_its_marks() -> None:
    steps = [SimpleNamespace(t_start=2.0 * k, t_end=2.0 * k + 2.0, action=a, observation=o,
                             marginals={"HP": 0.1 * k, "NNP": 0.05})
             for k, (a, o) in enumerate([("FP", "none"), ("FP", "EPS_NVP"), ("RL", "none"),
                                         ("FP", "WIFI")])]
    fig, (belief, observed) = plt.subplots(2)
    belief_panels(belief, observed, steps)
    labels = [t.get_text() for t in observed.get_yticklabels()]
    assert labels == [*OBSERVATIONS, "WIFI"]
    marks = {int(line.get_ydata()[0]): list(line.get_xdata())
             for line in observed.get_lines() if len(line.get_xdata())}
    assert marks == {labels.index("EPS"): [4.0], labels.index("NVP"): [4.0],
                     labels.index("WIFI"): [8.0]}
    plt.close(fig)
