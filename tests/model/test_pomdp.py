import numpy as np
import pytest
import scipy.sparse as sp

from vigia.errors import ModelError, UnknownNameError
from vigia.model import POMDP, WILDCARD, RewardRules, check_consistency, choose_storage

W = WILDCARD


def two_state(rules: list[tuple[int, int, int, int, float]]) -> POMDP:
    T = (np.array([[0.7, 0.3], [0.2, 0.8]]),)
    O = (np.array([[0.9, 0.1], [0.4, 0.6]]),)
    return POMDP(("s0", "s1"), ("a",), ("z0", "z1"), 0.9, np.array([0.5, 0.5]), T, O,
                 RewardRules.from_rows(rules))


def brute_force(model: POMDP) -> np.ndarray:
    S, Z = model.num_states, model.num_observations
    R = np.zeros((model.num_actions, S))
    for a in range(model.num_actions):
        for s in range(S):
            for s2 in range(S):
                for z in range(Z):
                    v = 0.0
                    for ra, rs, rs2, rz, rv in model.rewards.rows():
                        if all(x in (W, y) for x, y in ((ra, a), (rs, s), (rs2, s2), (rz, z))):
                            v = rv
                    R[a, s] += model.T[a][s, s2] * model.O[a][s2, z] * v
    return R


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


def test_consistency_reports_bad_rows_and_names():
    bad = POMDP(("s0", "s1"), ("a",), ("z",), 0.9, np.array([0.5, 0.5]),
                (np.array([[0.5, 0.4], [0.0, 1.0]]),), (np.ones((2, 1)),),
                RewardRules.from_rows([]), source="bad.pomdp")
    with pytest.raises(ModelError, match=r"(?s)bad.pomdp.*T\[a\] row 's0' sums to 0.9"):
        check_consistency(bad)
    check_consistency(two_state([]))


def test_unknown_name_suggests():
    with pytest.raises(UnknownNameError, match="did you mean 's1'"):
        two_state([]).state_index("s_1")


def test_choose_storage():
    big = sp.random_array((3000, 3000), density=0.001, format="csr", random_state=0)
    assert sp.issparse(choose_storage(big))
    assert isinstance(choose_storage(big, "dense"), np.ndarray)
    assert isinstance(choose_storage(np.eye(3)), np.ndarray)
    assert sp.issparse(choose_storage(np.eye(3), "sparse"))
