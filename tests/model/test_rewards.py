"""Expected rewards R(a, s) from Cassandra-style entries match a brute-force sum over (s', z)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vigia.model import POMDP, WILDCARD, RewardRules

W = WILDCARD


def brute_force(model: POMDP) -> np.ndarray:
    """``sum_{s', z} T O R(a, s, s', z)``, each R the last matching entry: the definition."""
    S, Z = model.num_states, model.num_observations
    R = np.zeros((model.num_actions, S))
    for a in range(model.num_actions):
        T, O = model.dense_T(a), model.dense_O(a)
        for s in range(S):
            for s2 in range(S):
                for z in range(Z):
                    v = 0.0
                    for rule in model.rewards.rows():
                        if all(x in (W, y) for x, y in zip(rule[:4], (a, s, s2, z),
                                                           strict=True)):
                            v = rule[4]
                    R[a, s] += T[s, s2] * O[s2, z] * v
    return R


def two_state(rules: list[tuple[int, int, int, int, float]]) -> POMDP:
    T = (np.array([[0.7, 0.3], [0.2, 0.8]]),)
    O = (np.array([[0.9, 0.1], [0.4, 0.6]]),)
    return POMDP(("s0", "s1"), ("a",), ("z0", "z1"), 0.9, np.array([0.5, 0.5]), T, O,
                 RewardRules.from_rows(rules))


@pytest.mark.parametrize(
    "rules",
    [
        [],
        [(W, W, W, W, 1.0)],
        [(0, 1, W, W, 2.0), (W, W, W, W, -1.0)],
        [(W, W, W, W, -1.0), (0, 1, W, W, 2.0)],
        [(0, W, 1, W, 5.0), (0, 0, W, W, 1.0)],
        [(0, 0, W, W, 1.0), (0, W, 1, 0, 5.0), (0, 1, W, 1, -3.0)],
        [(0, W, W, 1, 4.0), (0, W, 0, W, 2.0), (0, 1, 1, 1, 7.0)],
    ],
)
def test_expected_rewards_match_brute_force(rules):
    model = two_state(rules)
    np.testing.assert_allclose(model.R, brute_force(model), atol=1e-12)


@st.composite
def models(draw) -> POMDP:
    S, A, Z = draw(st.integers(1, 4)), draw(st.integers(1, 3)), draw(st.integers(1, 3))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))

    def stochastic(rows: int, cols: int) -> np.ndarray:
        m = rng.random((rows, cols)) * (rng.random((rows, cols)) < 0.6)
        m[np.arange(rows), rng.integers(cols, size=rows)] += 0.1
        return m / m.sum(axis=1, keepdims=True)

    field = lambda n: st.one_of(st.just(W), st.integers(0, n - 1))  # noqa: E731
    rules = draw(st.lists(st.tuples(field(A), field(S), field(S), field(Z),
                                    st.integers(-9, 9).map(float)), max_size=10))
    model = POMDP(tuple(f"s{i}" for i in range(S)), tuple(f"a{i}" for i in range(A)),
                  tuple(f"z{i}" for i in range(Z)), 0.9, np.full(S, 1 / S),
                  tuple(stochastic(S, S) for _ in range(A)),
                  tuple(stochastic(S, Z) for _ in range(A)), RewardRules.from_rows(rules))
    return model.with_storage(draw(st.sampled_from(["dense", "sparse"])))


@settings(max_examples=80, deadline=None)
@given(models())
def test_expected_rewards_of_random_rules_match_brute_force(model):
    np.testing.assert_allclose(model.R, brute_force(model), atol=1e-12)
