"""The lidar's ray casting against segments, compiled: IR-SIM's ``cast_ray_segments``, to the bit.

IR-SIM casts a scan as a dozen numpy operations on a (segments x beams) matrix, ~0.25 ms a scan
on the bench's floors, most of it numpy's per-call overhead. :func:`cast` does the same
arithmetic in the same order: the two (segments x 2) @ (2 x beams) products through numpy (so
they take the same BLAS path, whose fused multiply-adds a compiled loop would not reproduce), the
rest (the divisions, the hit tests, the collinear overlaps, the nearest hit per beam) in one
numba loop with no fast-math, whose IEEE operations are numpy's. tests/bench/test_raycast.py
compares it with IR-SIM's on random scenes.
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: IR-SIM's ``ORIGIN_EPS`` (hits nearer than this are the origin itself) and its segment block.
ORIGIN_EPS = 1e-9
CHUNK = 1024
#: A hit is *clear* (the beam surely crosses the segment's interior, whatever the rounding) when
#: the beam crosses at more than ``CLEAR_ANGLE`` (as the denominator: |segment| sin(angle)),
#: farther than ``CLEAR`` from the segment's ends and from the beam's. With coordinates under
#: 1 km the rounding of ``t`` and the position along the segment is below 1e-9.
CLEAR, CLEAR_ANGLE = 1e-7, 1e-5


def cast(origin: np.ndarray, directions: np.ndarray, starts: np.ndarray, ends: np.ndarray,
         max_range: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per beam (``origin + t * directions[i]``), the nearest hit on a segment
    ``starts[m] -> ends[m]`` with ``ORIGIN_EPS < t <= max_range`` (else ``max_range``), the
    segment's index (-1 for none; of equally near segments, the first) and whether that hit is
    clear (see :data:`CLEAR`; False where there is none)."""
    ranges = np.full(len(directions), float(max_range))
    hit = np.full(len(directions), -1, dtype=np.int64)
    clear = np.zeros(len(directions), dtype=np.bool_)
    perpendicular = np.column_stack((-directions[:, 1], directions[:, 0])).T
    for first in range(0, len(starts), CHUNK):
        seg_start, seg_end = starts[first:first + CHUNK], ends[first:first + CHUNK]
        vectors = seg_end - seg_start
        to_origin = origin - seg_start
        with np.errstate(all="ignore"):
            _nearest(vectors @ perpendicular, to_origin @ perpendicular, vectors, to_origin,
                     seg_start, seg_end, origin, directions, float(max_range), first, ranges,
                     hit, clear)
    return ranges, hit, clear


@njit(cache=True)
def _nearest(denominator: np.ndarray, numerator: np.ndarray, vectors: np.ndarray,
             to_origin: np.ndarray, seg_start: np.ndarray, seg_end: np.ndarray,
             origin: np.ndarray, directions: np.ndarray, max_range: float, first: int,
             ranges: np.ndarray, hit: np.ndarray, clear: np.ndarray
             ) -> None:  # pragma: no cover - compiled
    segments, beams = denominator.shape
    cross = vectors[:, 0] * to_origin[:, 1] - vectors[:, 1] * to_origin[:, 0]
    for i in range(beams):
        best, at, sure = np.inf, -1, False
        for m in range(segments):
            d, crossing = np.inf, False
            den = denominator[m, i]
            if den != 0:
                position = numerator[m, i] / den
                t = cross[m] / den
                if 0 <= position <= 1 and ORIGIN_EPS < t <= max_range:
                    d = t
                    crossing = (abs(den) > CLEAR_ANGLE and CLEAR < position < 1 - CLEAR
                                and ORIGIN_EPS + CLEAR < t < max_range - CLEAR)
            elif abs(cross[m]) <= ORIGIN_EPS:  # the beam runs along the segment
                dx, dy = directions[i, 0], directions[i, 1]
                a = (seg_start[m, 0] - origin[0]) * dx + (seg_start[m, 1] - origin[1]) * dy
                b = (seg_end[m, 0] - origin[0]) * dx + (seg_end[m, 1] - origin[1]) * dy
                low, high = min(a, b), max(a, b)
                t = low if low > ORIGIN_EPS else min(high, max_range)
                if high > ORIGIN_EPS and low <= max_range and t <= max_range:
                    d = t
            if d < best:
                best, at, sure = d, m, crossing
        if at >= 0 and (hit[i] < 0 or best < ranges[i]):
            ranges[i], hit[i], clear[i] = best, first + at, sure
