"""Property tests: a belief stays a probability distribution over long random runs."""

import warnings

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from vigia.belief import BeliefUpdater, ImpossibleObservationWarning
from vigia.model import POMDP, RewardRules


def assert_distribution(b: np.ndarray) -> None:
    assert np.all(np.isfinite(b)) and b.min() >= 0.0
    assert abs(b.sum() - 1.0) <= 1e-9


def random_run(model: POMDP, seed: int, steps: int, batch: int = 4) -> None:
    """Follow ``batch`` true trajectories of ``model`` with random actions, updating beliefs
    by both the single and the batched update, and check every belief on the way."""
    rng = np.random.default_rng(seed)
    updater = BeliefUpdater(model)
    S, A, Z = model.num_states, model.num_actions, model.num_observations
    states = rng.choice(S, size=batch, p=model.start)
    beliefs = np.tile(model.start, (batch, 1))
    for _ in range(steps):
        actions = rng.integers(A, size=batch)
        nxt = np.array([rng.choice(S, p=model.dense_T(a)[s] / model.dense_T(a)[s].sum())
                        for a, s in zip(actions, states, strict=True)])
        obs = np.array([rng.choice(Z, p=model.dense_O(a)[s] / model.dense_O(a)[s].sum())
                        for a, s in zip(actions, nxt, strict=True)])
        single = updater.update(beliefs[0], int(actions[0]), int(obs[0]))
        beliefs = updater.update_batch(beliefs, actions, obs)
        np.testing.assert_allclose(beliefs[0], single, rtol=1e-9, atol=1e-12)
        for b in beliefs:
            assert_distribution(b)
        states = nxt


def random_model(seed: int, S: int, A: int, Z: int, zeros: float) -> POMDP:
    rng = np.random.default_rng(seed)

    def rows(n: int, m: int) -> np.ndarray:
        x = rng.random((n, m)) ** 4 * (rng.random((n, m)) >= zeros)
        x[np.arange(n), rng.integers(0, m, n)] += 1e-3
        return x / x.sum(axis=1, keepdims=True)

    return POMDP(tuple(f"s{i}" for i in range(S)), tuple(f"a{i}" for i in range(A)),
                 tuple(f"z{i}" for i in range(Z)), 0.9, rng.dirichlet(np.ones(S)),
                 tuple(rows(S, S) for _ in range(A)), tuple(rows(S, Z) for _ in range(A)),
                 RewardRules.from_rows([]))


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), S=st.integers(1, 12), A=st.integers(1, 4),
       Z=st.integers(1, 6), zeros=st.floats(0.0, 0.9),
       storage=st.sampled_from(["dense", "sparse"]))
def test_random_models_keep_distributions(seed, S, A, Z, zeros, storage):
    random_run(random_model(seed, S, A, Z, zeros).with_storage(storage), seed, steps=100)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), zeros=st.floats(0.3, 0.9))
def test_any_observation_with_prediction_fallback_keeps_a_distribution(seed, zeros):
    model = random_model(seed, 6, 3, 4, zeros)
    updater = BeliefUpdater(model, on_impossible="predict")
    rng = np.random.default_rng(seed)
    b = model.start
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ImpossibleObservationWarning)
        for _ in range(200):
            b = updater.update(b, int(rng.integers(3)), int(rng.integers(4)))
            assert_distribution(b)
