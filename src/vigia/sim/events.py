"""Common random numbers, and inverse-CDF sampling that turns them into events.

Common random numbers (CRN) are realized so: every episode owns two uniforms per step, one for
its next state and one for its observation, plus one for its starting state. They come from
one seeded stream per block of :data:`BLOCK` episodes (``SeedSequence(seed, spawn_key=(stream,
block))``), drawn in step order, so a rerun of any strategy meets exactly the same uniforms,
whatever the number of episodes simulated at once. Each uniform is
turned into an event by inverting the cumulative distribution of the row it is sampled from:
where two strategies reach the same state with the same action, they meet the same next state
and the same observation.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from vigia.errors import ConfigError
from vigia.model import Matrix

#: Episodes per random stream; episodes are simulated in chunks of whole blocks.
BLOCK = 1024


@dataclass(frozen=True)
class CommonDraws:
    """The uniforms of ``episodes`` episodes, reproducible from ``seed``, the same for everyone."""

    seed: int
    episodes: int
    #: Tells apart sets of episodes drawn from one seed (a full run and a parameter sweep).
    stream: int = 0

    def __post_init__(self) -> None:
        if self.episodes < 1:
            raise ConfigError(f"episodes must be at least 1, got {self.episodes}")

    @property
    def num_blocks(self) -> int:
        return -(-self.episodes // BLOCK)

    def block_sizes(self) -> list[int]:
        full, rest = divmod(self.episodes, BLOCK)
        return [BLOCK] * full + ([rest] if rest else [])

    def uniforms(self, blocks: Sequence[int]) -> Iterator[np.ndarray]:
        """For the episodes of ``blocks``: first the start uniforms ``(n,)``, then per step the
        transition and observation uniforms ``(n, 2)``, without end."""
        sizes = self.block_sizes()
        generators = [
            np.random.Generator(np.random.PCG64(np.random.SeedSequence(self.seed,
                                                                       spawn_key=(self.stream, b))))
            for b in blocks
        ]
        yield np.concatenate([g.random(sizes[b]) for g, b in zip(generators, blocks, strict=True)])
        while True:
            yield np.concatenate([g.random((sizes[b], 2))
                                  for g, b in zip(generators, blocks, strict=True)])


class RowSampler:
    """Samples a column of a row-stochastic matrix by inverse CDF, many rows at once.

    The rows of all actions are stacked (row ``a * S + s``) in one CSR array, so a batch with
    mixed actions is one ``searchsorted``; dense and sparse models take the same path.
    """

    def __init__(self, matrices: Sequence[Matrix]) -> None:
        stacked = sp.csr_array(sp.vstack([sp.csr_array(m) for m in matrices], format="csr"))
        stacked.eliminate_zeros()
        stacked.sort_indices()
        self._columns = stacked.indices
        self._indptr = stacked.indptr
        self._cumulative = np.cumsum(stacked.data)
        before = np.concatenate(([0.0], self._cumulative))
        self._row_start = before[self._indptr[:-1]]
        self._row_mass = before[self._indptr[1:]] - self._row_start

    def sample(self, rows: np.ndarray, uniforms: np.ndarray) -> np.ndarray:
        """The column drawn for each of ``rows`` with the matching uniform in ``[0, 1)``."""
        target = self._row_start[rows] + uniforms * self._row_mass[rows]
        position = np.searchsorted(self._cumulative, target, side="right")
        position = np.clip(position, self._indptr[rows], self._indptr[rows + 1] - 1)
        return self._columns[position]
