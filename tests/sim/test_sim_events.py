"""Common random numbers and inverse-CDF sampling."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from vigia.errors import ConfigError
from vigia.sim.events import BLOCK, CommonDraws, RowSampler


def test_same_seed_same_uniforms_and_streams_differ() -> None:
    a = CommonDraws(7, 1500).uniforms([0, 1])
    b = CommonDraws(7, 1500).uniforms([0, 1])
    other = CommonDraws(7, 1500, stream=1).uniforms([0, 1])
    for _ in range(4):
        x, y, z = next(a), next(b), next(other)
        assert np.array_equal(x, y)
        assert not np.allclose(x, z)


def test_block_uniforms_do_not_depend_on_what_else_is_drawn() -> None:
    alone = CommonDraws(3, 3 * BLOCK).uniforms([1])
    together = CommonDraws(3, 3 * BLOCK).uniforms([0, 1])
    for _ in range(3):
        assert np.array_equal(next(alone), next(together)[BLOCK:])


def test_block_sizes_cover_the_episodes() -> None:
    draws = CommonDraws(0, 2 * BLOCK + 5)
    assert draws.block_sizes() == [BLOCK, BLOCK, 5]
    assert next(draws.uniforms(range(draws.num_blocks))).shape == (2 * BLOCK + 5,)


@pytest.mark.parametrize("episodes", [0, -3])
def test_episodes_below_one_is_an_error(episodes: int) -> None:
    with pytest.raises(ConfigError, match="at least 1"):
        CommonDraws(0, episodes)


@pytest.mark.parametrize("sparse", [False, True])
def test_row_sampler_follows_each_row(sparse: bool) -> None:
    rows = np.array([[0.2, 0.0, 0.8], [0.0, 1.0, 0.0], [0.5, 0.25, 0.25]])
    other = np.array([[0.0, 0.0, 1.0], [1 / 3, 1 / 3, 1 / 3], [0.9, 0.1, 0.0]])
    matrices = [sp.csr_array(m) if sparse else m for m in (rows, other)]
    sampler = RowSampler(matrices)
    stacked = np.vstack([rows, other])
    n = 60_000
    u = np.random.default_rng(1).random(n)
    for r in range(6):
        drawn = sampler.sample(np.full(n, r), u)
        freq = np.bincount(drawn, minlength=3) / n
        assert np.allclose(freq, stacked[r], atol=0.01)
        assert np.all(stacked[r][drawn] > 0)  # never a column of probability 0


def test_row_sampler_is_monotone_in_the_uniform() -> None:
    sampler = RowSampler([np.array([[0.3, 0.0, 0.7]])])
    u = np.array([0.0, 0.29999, 0.3, 0.99999999])
    assert sampler.sample(np.zeros(4, dtype=np.int64), u).tolist() == [0, 0, 2, 2]
