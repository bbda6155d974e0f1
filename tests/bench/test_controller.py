"""The controller reads the room straight ahead from its row of the headings' room: the same
number as a scan of the one heading, to the bit."""

from __future__ import annotations

import numpy as np

from vigia.bench.controller import AHEAD
from vigia.monitors.geometry import HEADINGS, free_distance


def test_the_room_ahead_is_the_zero_headings_row() -> None:
    rng = np.random.default_rng(5)
    for _ in range(300):
        points = rng.uniform(-4.0, 4.0, (int(rng.integers(0, 60)), 2))
        points[: len(points) // 3, 1] = np.round(points[: len(points) // 3, 1], 1)
        alone = free_distance(points, np.zeros(1), 0.3, 4.0)[0]
        assert free_distance(points, HEADINGS, 0.3, 4.0)[AHEAD] == alone
