"""The tile kernel's innermost step, one statement per lane.

A tile holds ``TILE`` beliefs side by side, state-major (the ``TILE`` numbers of one state are
contiguous), so a factor's entry ``f[l, j]`` adds ``f[l, j] x[l, :]`` to ``y[j, :]`` for every
belief of the tile at once. Each helper computes one output row from up to four input rows and
stores it once: the sums stay in registers, and every load comes before every store, so that
LLVM's SLP vectorizer (numba leaves it off; :func:`vigia.belief.kernel.slp_vectorized` turns it
on while the tile kernel compiles) packs the lanes into machine vectors. The helpers are
written out, since numba unrolls a constant loop before that pass could see it: the part
between the markers is :func:`lanes_source` ``(TILE)`` (``python -m vigia.belief._lanes``
prints it; tests/belief check that it is up to date). ``least`` keeps each lane's minimum.
"""

from __future__ import annotations

import sys

import numba
import numpy as np

#: Beliefs per tile: 16 float64 lanes are four AVX2 vectors (two AVX-512 ones).
TILE = 16
#: Multiply-adds may fuse (one rounding instead of two); nothing is reassociated, so each lane
#: sums its terms in the order written.
CONTRACT = {"contract"}
#: The helpers: (input rows, adds to the output row rather than writing it).
HELPERS = ((1, False), (2, False), (3, False), (4, False), (1, True), (4, True))
BEGIN, END = "# -- begin lanes_source(TILE) --\n", "# -- end lanes_source(TILE) --\n"


def lanes_source(tile: int) -> str:
    """The helpers for tiles of ``tile`` lanes, as Python source. Offsets are unsigned: an
    unsigned index gets no negative-index check, which would hide from the vectorizer that the
    addresses are consecutive."""
    parts = ["\n".join(f"_L{w} = np.uint64({w})" for w in range(tile))]
    for n, add in HELPERS:
        sources = ", ".join(f"s{i}" for i in range(n))
        values = ", ".join(f"v{i}" for i in range(n))
        sums = " + ".join(f"v{i} src[s{i}:]" for i in range(n))
        lines = ['@numba.njit(cache=True, nogil=True, fastmath=CONTRACT, inline="always")',
                 f"def row{n}{'_add' if add else ''}(dst, d, src, {sources}, {values}):"
                 "  # pragma: no cover",
                 f'    """``dst[d:d + TILE] {"+=" if add else "="} {sums}``."""']
        for w in range(tile):
            terms = " + ".join(f"v{i} * src[s{i} + _L{w}]" for i in range(n))
            lines += ([f"    a{w} = (dst[d + _L{w}]", f"          + {terms})"] if add
                      else [f"    a{w} = {terms}"])
        lines += [f"    dst[d + _L{w}] = a{w}" for w in range(tile)]
        parts.append("\n".join(lines))
    parts.append("\n".join(
        ['@numba.njit(cache=True, nogil=True, inline="always")',
         "def least(dst, d, src, s0):  # pragma: no cover",
         '    """``dst[d:d + TILE] = min(dst[d:d + TILE], src[s0:])``."""']
        + [f"    a{w} = min(dst[d + _L{w}], src[s0 + _L{w}])" for w in range(tile)]
        + [f"    dst[d + _L{w}] = a{w}" for w in range(tile)]))
    return "\n\n\n".join(parts) + "\n"


if __name__ == "__main__":  # pragma: no cover
    sys.stdout.write(BEGIN + lanes_source(int(sys.argv[1]) if sys.argv[1:] else TILE) + END)


# -- begin lanes_source(TILE) --
_L0 = np.uint64(0)
_L1 = np.uint64(1)
_L2 = np.uint64(2)
_L3 = np.uint64(3)
_L4 = np.uint64(4)
_L5 = np.uint64(5)
_L6 = np.uint64(6)
_L7 = np.uint64(7)
_L8 = np.uint64(8)
_L9 = np.uint64(9)
_L10 = np.uint64(10)
_L11 = np.uint64(11)
_L12 = np.uint64(12)
_L13 = np.uint64(13)
_L14 = np.uint64(14)
_L15 = np.uint64(15)


@numba.njit(cache=True, nogil=True, fastmath=CONTRACT, inline="always")
def row1(dst, d, src, s0, v0):  # pragma: no cover
    """``dst[d:d + TILE] = v0 src[s0:]``."""
    a0 = v0 * src[s0 + _L0]
    a1 = v0 * src[s0 + _L1]
    a2 = v0 * src[s0 + _L2]
    a3 = v0 * src[s0 + _L3]
    a4 = v0 * src[s0 + _L4]
    a5 = v0 * src[s0 + _L5]
    a6 = v0 * src[s0 + _L6]
    a7 = v0 * src[s0 + _L7]
    a8 = v0 * src[s0 + _L8]
    a9 = v0 * src[s0 + _L9]
    a10 = v0 * src[s0 + _L10]
    a11 = v0 * src[s0 + _L11]
    a12 = v0 * src[s0 + _L12]
    a13 = v0 * src[s0 + _L13]
    a14 = v0 * src[s0 + _L14]
    a15 = v0 * src[s0 + _L15]
    dst[d + _L0] = a0
    dst[d + _L1] = a1
    dst[d + _L2] = a2
    dst[d + _L3] = a3
    dst[d + _L4] = a4
    dst[d + _L5] = a5
    dst[d + _L6] = a6
    dst[d + _L7] = a7
    dst[d + _L8] = a8
    dst[d + _L9] = a9
    dst[d + _L10] = a10
    dst[d + _L11] = a11
    dst[d + _L12] = a12
    dst[d + _L13] = a13
    dst[d + _L14] = a14
    dst[d + _L15] = a15


@numba.njit(cache=True, nogil=True, fastmath=CONTRACT, inline="always")
def row2(dst, d, src, s0, s1, v0, v1):  # pragma: no cover
    """``dst[d:d + TILE] = v0 src[s0:] + v1 src[s1:]``."""
    a0 = v0 * src[s0 + _L0] + v1 * src[s1 + _L0]
    a1 = v0 * src[s0 + _L1] + v1 * src[s1 + _L1]
    a2 = v0 * src[s0 + _L2] + v1 * src[s1 + _L2]
    a3 = v0 * src[s0 + _L3] + v1 * src[s1 + _L3]
    a4 = v0 * src[s0 + _L4] + v1 * src[s1 + _L4]
    a5 = v0 * src[s0 + _L5] + v1 * src[s1 + _L5]
    a6 = v0 * src[s0 + _L6] + v1 * src[s1 + _L6]
    a7 = v0 * src[s0 + _L7] + v1 * src[s1 + _L7]
    a8 = v0 * src[s0 + _L8] + v1 * src[s1 + _L8]
    a9 = v0 * src[s0 + _L9] + v1 * src[s1 + _L9]
    a10 = v0 * src[s0 + _L10] + v1 * src[s1 + _L10]
    a11 = v0 * src[s0 + _L11] + v1 * src[s1 + _L11]
    a12 = v0 * src[s0 + _L12] + v1 * src[s1 + _L12]
    a13 = v0 * src[s0 + _L13] + v1 * src[s1 + _L13]
    a14 = v0 * src[s0 + _L14] + v1 * src[s1 + _L14]
    a15 = v0 * src[s0 + _L15] + v1 * src[s1 + _L15]
    dst[d + _L0] = a0
    dst[d + _L1] = a1
    dst[d + _L2] = a2
    dst[d + _L3] = a3
    dst[d + _L4] = a4
    dst[d + _L5] = a5
    dst[d + _L6] = a6
    dst[d + _L7] = a7
    dst[d + _L8] = a8
    dst[d + _L9] = a9
    dst[d + _L10] = a10
    dst[d + _L11] = a11
    dst[d + _L12] = a12
    dst[d + _L13] = a13
    dst[d + _L14] = a14
    dst[d + _L15] = a15


@numba.njit(cache=True, nogil=True, fastmath=CONTRACT, inline="always")
def row3(dst, d, src, s0, s1, s2, v0, v1, v2):  # pragma: no cover
    """``dst[d:d + TILE] = v0 src[s0:] + v1 src[s1:] + v2 src[s2:]``."""
    a0 = v0 * src[s0 + _L0] + v1 * src[s1 + _L0] + v2 * src[s2 + _L0]
    a1 = v0 * src[s0 + _L1] + v1 * src[s1 + _L1] + v2 * src[s2 + _L1]
    a2 = v0 * src[s0 + _L2] + v1 * src[s1 + _L2] + v2 * src[s2 + _L2]
    a3 = v0 * src[s0 + _L3] + v1 * src[s1 + _L3] + v2 * src[s2 + _L3]
    a4 = v0 * src[s0 + _L4] + v1 * src[s1 + _L4] + v2 * src[s2 + _L4]
    a5 = v0 * src[s0 + _L5] + v1 * src[s1 + _L5] + v2 * src[s2 + _L5]
    a6 = v0 * src[s0 + _L6] + v1 * src[s1 + _L6] + v2 * src[s2 + _L6]
    a7 = v0 * src[s0 + _L7] + v1 * src[s1 + _L7] + v2 * src[s2 + _L7]
    a8 = v0 * src[s0 + _L8] + v1 * src[s1 + _L8] + v2 * src[s2 + _L8]
    a9 = v0 * src[s0 + _L9] + v1 * src[s1 + _L9] + v2 * src[s2 + _L9]
    a10 = v0 * src[s0 + _L10] + v1 * src[s1 + _L10] + v2 * src[s2 + _L10]
    a11 = v0 * src[s0 + _L11] + v1 * src[s1 + _L11] + v2 * src[s2 + _L11]
    a12 = v0 * src[s0 + _L12] + v1 * src[s1 + _L12] + v2 * src[s2 + _L12]
    a13 = v0 * src[s0 + _L13] + v1 * src[s1 + _L13] + v2 * src[s2 + _L13]
    a14 = v0 * src[s0 + _L14] + v1 * src[s1 + _L14] + v2 * src[s2 + _L14]
    a15 = v0 * src[s0 + _L15] + v1 * src[s1 + _L15] + v2 * src[s2 + _L15]
    dst[d + _L0] = a0
    dst[d + _L1] = a1
    dst[d + _L2] = a2
    dst[d + _L3] = a3
    dst[d + _L4] = a4
    dst[d + _L5] = a5
    dst[d + _L6] = a6
    dst[d + _L7] = a7
    dst[d + _L8] = a8
    dst[d + _L9] = a9
    dst[d + _L10] = a10
    dst[d + _L11] = a11
    dst[d + _L12] = a12
    dst[d + _L13] = a13
    dst[d + _L14] = a14
    dst[d + _L15] = a15


@numba.njit(cache=True, nogil=True, fastmath=CONTRACT, inline="always")
def row4(dst, d, src, s0, s1, s2, s3, v0, v1, v2, v3):  # pragma: no cover
    """``dst[d:d + TILE] = v0 src[s0:] + v1 src[s1:] + v2 src[s2:] + v3 src[s3:]``."""
    a0 = v0 * src[s0 + _L0] + v1 * src[s1 + _L0] + v2 * src[s2 + _L0] + v3 * src[s3 + _L0]
    a1 = v0 * src[s0 + _L1] + v1 * src[s1 + _L1] + v2 * src[s2 + _L1] + v3 * src[s3 + _L1]
    a2 = v0 * src[s0 + _L2] + v1 * src[s1 + _L2] + v2 * src[s2 + _L2] + v3 * src[s3 + _L2]
    a3 = v0 * src[s0 + _L3] + v1 * src[s1 + _L3] + v2 * src[s2 + _L3] + v3 * src[s3 + _L3]
    a4 = v0 * src[s0 + _L4] + v1 * src[s1 + _L4] + v2 * src[s2 + _L4] + v3 * src[s3 + _L4]
    a5 = v0 * src[s0 + _L5] + v1 * src[s1 + _L5] + v2 * src[s2 + _L5] + v3 * src[s3 + _L5]
    a6 = v0 * src[s0 + _L6] + v1 * src[s1 + _L6] + v2 * src[s2 + _L6] + v3 * src[s3 + _L6]
    a7 = v0 * src[s0 + _L7] + v1 * src[s1 + _L7] + v2 * src[s2 + _L7] + v3 * src[s3 + _L7]
    a8 = v0 * src[s0 + _L8] + v1 * src[s1 + _L8] + v2 * src[s2 + _L8] + v3 * src[s3 + _L8]
    a9 = v0 * src[s0 + _L9] + v1 * src[s1 + _L9] + v2 * src[s2 + _L9] + v3 * src[s3 + _L9]
    a10 = v0 * src[s0 + _L10] + v1 * src[s1 + _L10] + v2 * src[s2 + _L10] + v3 * src[s3 + _L10]
    a11 = v0 * src[s0 + _L11] + v1 * src[s1 + _L11] + v2 * src[s2 + _L11] + v3 * src[s3 + _L11]
    a12 = v0 * src[s0 + _L12] + v1 * src[s1 + _L12] + v2 * src[s2 + _L12] + v3 * src[s3 + _L12]
    a13 = v0 * src[s0 + _L13] + v1 * src[s1 + _L13] + v2 * src[s2 + _L13] + v3 * src[s3 + _L13]
    a14 = v0 * src[s0 + _L14] + v1 * src[s1 + _L14] + v2 * src[s2 + _L14] + v3 * src[s3 + _L14]
    a15 = v0 * src[s0 + _L15] + v1 * src[s1 + _L15] + v2 * src[s2 + _L15] + v3 * src[s3 + _L15]
    dst[d + _L0] = a0
    dst[d + _L1] = a1
    dst[d + _L2] = a2
    dst[d + _L3] = a3
    dst[d + _L4] = a4
    dst[d + _L5] = a5
    dst[d + _L6] = a6
    dst[d + _L7] = a7
    dst[d + _L8] = a8
    dst[d + _L9] = a9
    dst[d + _L10] = a10
    dst[d + _L11] = a11
    dst[d + _L12] = a12
    dst[d + _L13] = a13
    dst[d + _L14] = a14
    dst[d + _L15] = a15


@numba.njit(cache=True, nogil=True, fastmath=CONTRACT, inline="always")
def row1_add(dst, d, src, s0, v0):  # pragma: no cover
    """``dst[d:d + TILE] += v0 src[s0:]``."""
    a0 = (dst[d + _L0]
          + v0 * src[s0 + _L0])
    a1 = (dst[d + _L1]
          + v0 * src[s0 + _L1])
    a2 = (dst[d + _L2]
          + v0 * src[s0 + _L2])
    a3 = (dst[d + _L3]
          + v0 * src[s0 + _L3])
    a4 = (dst[d + _L4]
          + v0 * src[s0 + _L4])
    a5 = (dst[d + _L5]
          + v0 * src[s0 + _L5])
    a6 = (dst[d + _L6]
          + v0 * src[s0 + _L6])
    a7 = (dst[d + _L7]
          + v0 * src[s0 + _L7])
    a8 = (dst[d + _L8]
          + v0 * src[s0 + _L8])
    a9 = (dst[d + _L9]
          + v0 * src[s0 + _L9])
    a10 = (dst[d + _L10]
          + v0 * src[s0 + _L10])
    a11 = (dst[d + _L11]
          + v0 * src[s0 + _L11])
    a12 = (dst[d + _L12]
          + v0 * src[s0 + _L12])
    a13 = (dst[d + _L13]
          + v0 * src[s0 + _L13])
    a14 = (dst[d + _L14]
          + v0 * src[s0 + _L14])
    a15 = (dst[d + _L15]
          + v0 * src[s0 + _L15])
    dst[d + _L0] = a0
    dst[d + _L1] = a1
    dst[d + _L2] = a2
    dst[d + _L3] = a3
    dst[d + _L4] = a4
    dst[d + _L5] = a5
    dst[d + _L6] = a6
    dst[d + _L7] = a7
    dst[d + _L8] = a8
    dst[d + _L9] = a9
    dst[d + _L10] = a10
    dst[d + _L11] = a11
    dst[d + _L12] = a12
    dst[d + _L13] = a13
    dst[d + _L14] = a14
    dst[d + _L15] = a15


@numba.njit(cache=True, nogil=True, fastmath=CONTRACT, inline="always")
def row4_add(dst, d, src, s0, s1, s2, s3, v0, v1, v2, v3):  # pragma: no cover
    """``dst[d:d + TILE] += v0 src[s0:] + v1 src[s1:] + v2 src[s2:] + v3 src[s3:]``."""
    a0 = (dst[d + _L0]
          + v0 * src[s0 + _L0] + v1 * src[s1 + _L0] + v2 * src[s2 + _L0] + v3 * src[s3 + _L0])
    a1 = (dst[d + _L1]
          + v0 * src[s0 + _L1] + v1 * src[s1 + _L1] + v2 * src[s2 + _L1] + v3 * src[s3 + _L1])
    a2 = (dst[d + _L2]
          + v0 * src[s0 + _L2] + v1 * src[s1 + _L2] + v2 * src[s2 + _L2] + v3 * src[s3 + _L2])
    a3 = (dst[d + _L3]
          + v0 * src[s0 + _L3] + v1 * src[s1 + _L3] + v2 * src[s2 + _L3] + v3 * src[s3 + _L3])
    a4 = (dst[d + _L4]
          + v0 * src[s0 + _L4] + v1 * src[s1 + _L4] + v2 * src[s2 + _L4] + v3 * src[s3 + _L4])
    a5 = (dst[d + _L5]
          + v0 * src[s0 + _L5] + v1 * src[s1 + _L5] + v2 * src[s2 + _L5] + v3 * src[s3 + _L5])
    a6 = (dst[d + _L6]
          + v0 * src[s0 + _L6] + v1 * src[s1 + _L6] + v2 * src[s2 + _L6] + v3 * src[s3 + _L6])
    a7 = (dst[d + _L7]
          + v0 * src[s0 + _L7] + v1 * src[s1 + _L7] + v2 * src[s2 + _L7] + v3 * src[s3 + _L7])
    a8 = (dst[d + _L8]
          + v0 * src[s0 + _L8] + v1 * src[s1 + _L8] + v2 * src[s2 + _L8] + v3 * src[s3 + _L8])
    a9 = (dst[d + _L9]
          + v0 * src[s0 + _L9] + v1 * src[s1 + _L9] + v2 * src[s2 + _L9] + v3 * src[s3 + _L9])
    a10 = (dst[d + _L10]
          + v0 * src[s0 + _L10] + v1 * src[s1 + _L10] + v2 * src[s2 + _L10] + v3 * src[s3 + _L10])
    a11 = (dst[d + _L11]
          + v0 * src[s0 + _L11] + v1 * src[s1 + _L11] + v2 * src[s2 + _L11] + v3 * src[s3 + _L11])
    a12 = (dst[d + _L12]
          + v0 * src[s0 + _L12] + v1 * src[s1 + _L12] + v2 * src[s2 + _L12] + v3 * src[s3 + _L12])
    a13 = (dst[d + _L13]
          + v0 * src[s0 + _L13] + v1 * src[s1 + _L13] + v2 * src[s2 + _L13] + v3 * src[s3 + _L13])
    a14 = (dst[d + _L14]
          + v0 * src[s0 + _L14] + v1 * src[s1 + _L14] + v2 * src[s2 + _L14] + v3 * src[s3 + _L14])
    a15 = (dst[d + _L15]
          + v0 * src[s0 + _L15] + v1 * src[s1 + _L15] + v2 * src[s2 + _L15] + v3 * src[s3 + _L15])
    dst[d + _L0] = a0
    dst[d + _L1] = a1
    dst[d + _L2] = a2
    dst[d + _L3] = a3
    dst[d + _L4] = a4
    dst[d + _L5] = a5
    dst[d + _L6] = a6
    dst[d + _L7] = a7
    dst[d + _L8] = a8
    dst[d + _L9] = a9
    dst[d + _L10] = a10
    dst[d + _L11] = a11
    dst[d + _L12] = a12
    dst[d + _L13] = a13
    dst[d + _L14] = a14
    dst[d + _L15] = a15


@numba.njit(cache=True, nogil=True, inline="always")
def least(dst, d, src, s0):  # pragma: no cover
    """``dst[d:d + TILE] = min(dst[d:d + TILE], src[s0:])``."""
    a0 = min(dst[d + _L0], src[s0 + _L0])
    a1 = min(dst[d + _L1], src[s0 + _L1])
    a2 = min(dst[d + _L2], src[s0 + _L2])
    a3 = min(dst[d + _L3], src[s0 + _L3])
    a4 = min(dst[d + _L4], src[s0 + _L4])
    a5 = min(dst[d + _L5], src[s0 + _L5])
    a6 = min(dst[d + _L6], src[s0 + _L6])
    a7 = min(dst[d + _L7], src[s0 + _L7])
    a8 = min(dst[d + _L8], src[s0 + _L8])
    a9 = min(dst[d + _L9], src[s0 + _L9])
    a10 = min(dst[d + _L10], src[s0 + _L10])
    a11 = min(dst[d + _L11], src[s0 + _L11])
    a12 = min(dst[d + _L12], src[s0 + _L12])
    a13 = min(dst[d + _L13], src[s0 + _L13])
    a14 = min(dst[d + _L14], src[s0 + _L14])
    a15 = min(dst[d + _L15], src[s0 + _L15])
    dst[d + _L0] = a0
    dst[d + _L1] = a1
    dst[d + _L2] = a2
    dst[d + _L3] = a3
    dst[d + _L4] = a4
    dst[d + _L5] = a5
    dst[d + _L6] = a6
    dst[d + _L7] = a7
    dst[d + _L8] = a8
    dst[d + _L9] = a9
    dst[d + _L10] = a10
    dst[d + _L11] = a11
    dst[d + _L12] = a12
    dst[d + _L13] = a13
    dst[d + _L14] = a14
    dst[d + _L15] = a15
# -- end lanes_source(TILE) --
