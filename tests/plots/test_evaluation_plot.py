"""The Figure-3-style chart: a PNG with one bar per strategy and start."""

from __future__ import annotations

import matplotlib.image as mpimg
import matplotlib.pyplot as plt
import numpy as np

from vigia.plots.evaluation import plot_evaluation
from vigia.sim.evaluation import Evaluation, Row


def _evaluation() -> Evaluation:
    rows = [Row(s, start, mean, ci, 100, k)
            for start, shift in (("nominal", 0.0), ("random", -3.0))
            for s, mean, ci, k in (("OMNI", 10.0, 0.0, None), ("MLS", 4.0, 0.5, None),
                                   ("D-MLS", -2.0, 1.0, 0.3))
            for mean in [mean + shift]]
    return Evaluation("models/x.pomdp", 0.85, 1, 100, 50, 0.01, rows, [])


def test_the_chart_is_written_as_a_png(tmp_path, monkeypatch) -> None:
    drawn = {}
    real_bar = plt.Axes.bar

    def spy(self, x, height, *args, **kwargs):
        drawn[kwargs["label"]] = (list(height), list(kwargs["yerr"]))
        return real_bar(self, x, height, *args, **kwargs)

    monkeypatch.setattr(plt.Axes, "bar", spy)
    path = plot_evaluation(_evaluation(), tmp_path / "deep" / "figure3.png")
    assert path.exists()
    image = mpimg.imread(path)
    assert image.ndim == 3 and image.shape[0] > 300 and image.shape[1] > 600
    assert np.ptp(image[..., :3]) > 0.5  # not a blank canvas
    assert drawn == {"start nominal": ([10.0, 4.0, -2.0], [0.0, 0.5, 1.0]),
                     "start random": ([7.0, 1.0, -5.0], [0.0, 0.5, 1.0])}
    assert plt.get_fignums() == []  # closed after saving
