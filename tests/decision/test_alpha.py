"""AlphaVectors and the POLICY decisor that acts by them."""

from __future__ import annotations

import numpy as np
import pytest

from vigia.decision import solved_decisor
from vigia.decision.alpha import AlphaVectorPolicy, AlphaVectors
from vigia.errors import ModelError, VigiaError
from vigia.model.pomdp import POMDP, RewardRules


def two_state_model(actions: int = 3) -> POMDP:
    eye, half = np.eye(2), np.full((2, 2), 0.5)
    return POMDP(("left", "right"), tuple(f"a{i}" for i in range(actions)), ("l", "r"), 0.9,
                 np.array([0.5, 0.5]), (eye,) * actions, (half,) * actions,
                 RewardRules.from_rows([]), "<two>")


VECTORS = AlphaVectors(np.array([0, 1, 2, 1]),
                       np.array([[10.0, -5.0], [-5.0, 10.0], [3.0, 3.0], [-6.0, 9.0]]))


def test_value_and_best_are_the_upper_surface() -> None:
    assert VECTORS.value(np.array([1.0, 0.0])) == 10.0
    assert VECTORS.best(np.array([1.0, 0.0])) == 0
    assert VECTORS.best(np.array([0.5, 0.5])) == 2
    assert VECTORS.value(np.array([0.5, 0.5])) == 3.0
    assert VECTORS.best(np.array([0.0, 1.0])) == 1
    assert len(VECTORS) == 4 and VECTORS.num_states == 2


@pytest.mark.parametrize(("actions", "vectors", "message"), [
    ([0], np.zeros((0, 2)), "non-empty"),
    ([0, 1], np.zeros((1, 2)), "1 alpha vectors but 2 actions"),
    ([-1], np.zeros((1, 2)), "non-negative integer"),
    ([0.5], np.zeros((1, 2)), "non-negative integer"),
    ([0], np.array([[np.nan, 0.0]]), "non-finite"),
])
def test_malformed_vectors_are_refused(actions, vectors, message) -> None:
    with pytest.raises(ModelError, match=message):
        AlphaVectors(np.array(actions), vectors)


def test_vectors_must_fit_the_model() -> None:
    with pytest.raises(ModelError, match="2 entries but <model> has 3 states"):
        AlphaVectorPolicy(POMDP(("a", "b", "c"), ("x",), ("o",), 0.9, np.full(3, 1 / 3),
                                (np.eye(3),), (np.ones((3, 1)),), RewardRules.from_rows([])),
                          AlphaVectors(np.array([0]), np.zeros((1, 2))))
    with pytest.raises(ModelError, match="names action 2 but <two> has only 2 actions"):
        AlphaVectorPolicy(two_state_model(actions=2), VECTORS)


def test_beliefs_of_the_wrong_shape_are_refused() -> None:
    policy = AlphaVectorPolicy(two_state_model(), VECTORS)
    with pytest.raises(VigiaError, match=r"shape \(3,\), expected \(S,\) with S=2"):
        policy.decide(np.ones(3) / 3)
    with pytest.raises(VigiaError, match=r"shape \(2,\), expected \(B, S\)"):
        policy.decide_batch(np.array([0.5, 0.5]))


def test_decide_explains_the_winner_and_the_best_other_action() -> None:
    policy = AlphaVectorPolicy(two_state_model(), VECTORS)
    decision = policy.decide(np.array([0.2, 0.8]))
    assert decision.action == 1 and decision.decisor == "POLICY"
    assert decision.numbers["vector"] == 1
    assert decision.numbers["value"] == pytest.approx(7.0)
    assert decision.numbers["runner_up"] == {"vector": 2, "action": "a2",
                                             "value": pytest.approx(3.0)}
    assert "a1" in decision.reason and "a2" in decision.reason


def test_a_single_action_policy_has_no_runner_up() -> None:
    policy = AlphaVectorPolicy(two_state_model(), AlphaVectors(np.array([2, 2]), np.eye(2)))
    decision = policy.decide(np.array([0.3, 0.7]))
    assert decision.action == 2 and "runner_up" not in decision.numbers


def test_decide_batch_agrees_with_decide() -> None:
    policy = AlphaVectorPolicy(two_state_model(), VECTORS)
    p = np.random.default_rng(3).random(200)
    beliefs = np.stack([p, 1 - p], axis=1)
    assert np.array_equal(policy.decide_batch(beliefs),
                          [policy.decide(b).action for b in beliefs])


def test_make_decisor_builds_the_policy_from_alpha() -> None:
    decisor = solved_decisor("POLICY", two_state_model(), alpha=VECTORS)
    assert isinstance(decisor, AlphaVectorPolicy)
    assert decisor.decide(np.array([1.0, 0.0])).action == 0
