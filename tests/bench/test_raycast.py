"""The compiled ray casting against IR-SIM's own (``cast_ray_segments``): the same ranges and hit
segments, bit for bit, on random scenes with the cases it treats apart (beams along a segment,
segments through the origin, ties, more segments than one block)."""

from __future__ import annotations

import numpy as np
import pytest

from vigia.bench import raycast

cast_ray_segments = pytest.importorskip(
    "irsim.lib.algorithm.ray_casting_2d").cast_ray_segments


def _scene(rng: np.random.Generator, segments: int, beams: int = 55
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    origin = rng.uniform(0.0, 20.0, 2)
    angles = rng.uniform(-np.pi, np.pi) + np.linspace(-0.75 * np.pi, 0.75 * np.pi, beams)
    ends = origin + 4.0 * np.column_stack((np.cos(angles), np.sin(angles)))
    directions = (ends - origin) / 4.0  # as IR-SIM derives them from its beam geometry
    starts = origin + rng.uniform(-5.0, 5.0, (segments, 2))
    stops = starts + rng.uniform(-3.0, 3.0, (segments, 2))
    # axis-aligned edges (the bench's boxes), edges along a beam, edges through the origin,
    # an edge repeated (a tie), a zero-length edge
    k = segments // 5
    stops[:k, 1] = starts[:k, 1]
    along = rng.integers(0, beams, k)
    starts[k:2 * k] = origin + rng.uniform(-1.0, 3.0, (k, 1)) * directions[along]
    stops[k:2 * k] = origin + rng.uniform(0.5, 5.0, (k, 1)) * directions[along]
    starts[2 * k:2 * k + 3] = origin
    starts[-2], stops[-2] = starts[-1], stops[-1]
    stops[-3] = starts[-3]
    return origin, directions, starts, stops


@pytest.mark.parametrize("segments", [0, 1, 12, 160, 2500])
def test_cast_matches_irsim_bit_for_bit(segments: int) -> None:
    rng = np.random.default_rng(segments)
    hits = 0
    for _ in range(40 if segments < 1000 else 3):
        origin, directions, starts, stops = _scene(rng, max(segments, 6))
        starts, stops = starts[:segments], stops[:segments]
        ranges, hit, _ = raycast.cast(origin, directions, starts, stops, 4.0)
        want_ranges, want_hit = cast_ray_segments(origin, directions, starts, stops, 4.0)
        assert np.array_equal(ranges, want_ranges)
        assert np.array_equal(hit, want_hit)
        hits += int((hit >= 0).sum())
    assert (hits > 0) == (segments > 0)


def test_a_beam_along_an_edge_meets_its_near_end() -> None:
    """The collinear case (a zero denominator), exactly: an edge ahead on the beam is met at its
    near end; one starting at the origin at its far end; one behind the origin not at all."""
    origin, directions = np.zeros(2), np.array([[1.0, 0.0], [0.0, 1.0]])
    starts = np.array([[2.5, 0.0], [0.0, 0.0], [0.0, -3.0]])
    stops = np.array([[1.5, 0.0], [0.0, 2.0], [0.0, -1.0]])
    for pick, want in (([0], [1.5, 4.0]), ([1], [4.0, 2.0]), ([2], [4.0, 4.0])):
        ranges, _, _ = raycast.cast(origin, directions, starts[pick], stops[pick], 4.0)
        assert ranges.tolist() == want
        assert np.array_equal(ranges, cast_ray_segments(origin, directions, starts[pick],
                                                        stops[pick], 4.0)[0])
