"""Exact step rewards: Cassandra's last-entry-wins, and their mean is the model's R."""

from __future__ import annotations

import numpy as np
import pytest

from vigia.model import WILDCARD
from vigia.sim import rewards
from vigia.sim.rewards import StepRewards


def _brute_force(model, a: int, s: int, s2: int, z: int) -> float:
    value = 0.0
    for ra, rs, rn, rz, rv in model.rewards.rows():
        if all(r in (WILDCARD, x) for r, x in ((ra, a), (rs, s), (rn, s2), (rz, z))):
            value = rv
    return value


@pytest.mark.parametrize("budget", [rewards.TABLE_BUDGET, 0])
def test_every_tuple_matches_the_last_matching_entry(make_random_model, monkeypatch,
                                                     budget: int) -> None:
    monkeypatch.setattr(rewards, "TABLE_BUDGET", budget)  # 0: match entries per step
    model = make_random_model(4)
    lookup = StepRewards(model)
    grid = np.array(np.meshgrid(*(range(n) for n in (2, 4, 4, 3)), indexing="ij"))
    a, s, s2, z = (g.ravel() for g in grid)
    expected = [_brute_force(model, *t) for t in zip(a, s, s2, z, strict=True)]
    assert np.allclose(lookup(a, s, s2, z), expected)


def test_expected_step_reward_is_the_model_r(make_random_model) -> None:
    model = make_random_model(5)
    lookup = StepRewards(model)
    S, Z = model.num_states, model.num_observations
    for a in range(model.num_actions):
        for s in range(S):
            T, O = model.dense_T(a)[s], model.dense_O(a)
            values = lookup(np.full(S * Z, a), np.full(S * Z, s), np.repeat(np.arange(S), Z),
                            np.tile(np.arange(Z), S))
            weights = (T[:, None] * O).ravel()
            assert np.isclose(weights @ values, model.R[a, s])


def test_unmatched_steps_get_zero_and_max_abs_counts_every_entry(make_random_model) -> None:
    model = make_random_model(6, detailed=False)
    rules = model.rewards
    lookup = StepRewards(model)
    assert lookup.max_abs == np.abs(rules.value).max()
    bare = type(model)(model.states, model.actions, model.observations, model.discount,
                       model.start, model.T, model.O, type(rules).from_rows([(1, 2, 3, 0, 4.0)]))
    got = StepRewards(bare)(np.array([1, 1, 0]), np.array([2, 2, 2]), np.array([3, 2, 3]),
                            np.array([0, 0, 0]))
    assert got.tolist() == [4.0, 0.0, 0.0]
