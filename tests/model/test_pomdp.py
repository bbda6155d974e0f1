import os

import numpy as np
import pytest
import scipy.sparse as sp

from vigia.errors import ModelError, UnknownNameError
from vigia.model import POMDP, WILDCARD, RewardRules, check_consistency, choose_storage
from vigia.model.pomdp import default_memory_budget, differences

W = WILDCARD


def two_state(rules: list[tuple[int, int, int, int, float]]) -> POMDP:
    T = (np.array([[0.7, 0.3], [0.2, 0.8]]),)
    O = (np.array([[0.9, 0.1], [0.4, 0.6]]),)
    return POMDP(("s0", "s1"), ("a",), ("z0", "z1"), 0.9, np.array([0.5, 0.5]), T, O,
                 RewardRules.from_rows(rules))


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


def test_differences_name_what_differs():
    base = two_state([(0, W, W, W, 1.0)])
    assert differences(base, base) == []
    assert differences(base, base.with_storage("sparse")) == ["T[a] differs (numbers or storage)",
                                                              "O[a] differs (numbers or storage)"]
    other = POMDP(base.states, base.actions, base.observations, 0.5, base.start[::-1] * 1,
                  base.T, base.O, RewardRules.from_rows([]))
    assert differences(base, other) == ["discount 0.9 != 0.5", "reward rules differ"]
    renamed = POMDP(("x", "y"), base.actions, base.observations, base.discount, base.start,
                    base.T, base.O, base.rewards)
    assert differences(base, renamed) == ["states differ"]


def test_default_memory_budget_is_half_the_memory(monkeypatch):
    pages = {"SC_PAGE_SIZE": 4096, "SC_PHYS_PAGES": 1000}
    monkeypatch.setattr(os, "sysconf", pages.__getitem__)
    assert default_memory_budget() == 4096 * 500
    monkeypatch.delattr(os, "sysconf")  # a platform without sysconf
    assert default_memory_budget() == 8 << 30
