"""Every public .POMDP file: beliefs stay distributions over long random runs (hypothesis)."""

from functools import cache
from pathlib import Path

import numpy as np
import scipy.sparse as sp
from hypothesis import given, note, settings
from hypothesis import strategies as st

from vigia.belief import BeliefUpdater
from vigia.formats.cassandra import read_pomdp
from vigia.model import POMDP, Matrix


@cache
def corpus_model(path: Path) -> POMDP:
    return read_pomdp(path)


def draw(matrix: Matrix, row: int, rng: np.random.Generator) -> int:
    """A column drawn from the distribution in ``row`` (dense or CSR, without densifying)."""
    if sp.issparse(matrix):
        start, stop = matrix.indptr[row], matrix.indptr[row + 1]
        columns, p = matrix.indices[start:stop], matrix.data[start:stop]
    else:
        p = matrix[row]
        columns = np.arange(p.size)
    return int(columns[rng.choice(p.size, p=p / p.sum())])


def random_run(model: POMDP, seed: int, steps: int, batch: int = 3) -> None:
    """Follow ``batch`` true trajectories with random actions; update their beliefs singly and
    as a batch; every belief must be a distribution and both updates must agree."""
    rng = np.random.default_rng(seed)
    updater = BeliefUpdater(model)
    states = [draw(sp.csr_array(model.start[None]), 0, rng) for _ in range(batch)]
    beliefs = np.tile(model.start, (batch, 1))
    for _ in range(steps):
        actions = rng.integers(model.num_actions, size=batch)
        states = [draw(model.T[a], s, rng) for a, s in zip(actions, states, strict=True)]
        obs = np.array([draw(model.O[a], s, rng) for a, s in zip(actions, states, strict=True)])
        single = updater.update(beliefs[0], int(actions[0]), int(obs[0]))
        beliefs = updater.update_batch(beliefs, actions, obs)
        assert np.all(np.isfinite(beliefs)) and beliefs.min() >= 0.0
        np.testing.assert_allclose(beliefs.sum(axis=1), 1.0, atol=1e-9)
        np.testing.assert_allclose(beliefs[0], single, rtol=1e-9, atol=1e-12)
        # The true state is never ruled out: the belief follows the real trajectory.
        assert np.all(beliefs[np.arange(batch), states] > 0.0)


def long_runs(model: POMDP, name: str):
    """The property for one model, over hypothesis-chosen seeds."""

    @settings(max_examples=3, deadline=None, database=None)
    @given(seed=st.integers(0, 2**32 - 1))
    def run(seed: int) -> None:
        note(name)
        random_run(model, seed, steps=60)

    return run


def test_every_corpus_model_keeps_beliefs_distributions(corpus_dir):
    paths = sorted(corpus_dir.glob("*.pomdp"))
    assert len(paths) >= 50
    for path in paths:
        long_runs(corpus_model(path), path.name)()
