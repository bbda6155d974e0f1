"""The COMDP solved on tensors against value iteration on the compiled (flat) model."""

from __future__ import annotations

import numpy as np
import pytest

from vigia.errors import MemoryBudgetError
from vigia.formats.embedded import robot_factored, robot_model
from vigia.solvers.factored import factored_comdp
from vigia.solvers.mdp import value_iteration


def test_factored_comdp_equals_flat_value_iteration():
    flat = value_iteration(robot_model())
    got = factored_comdp(robot_factored())
    np.testing.assert_allclose(got.Q, flat.Q, atol=1e-9)
    np.testing.assert_array_equal(got.policy, flat.policy)


def test_a_sub_model_holds_the_others_and_the_limit_is_typed():
    model = robot_factored()
    # Only NNP free, the rest nominal: the COMDP of a blocked path alone replans.
    sub = factored_comdp(model, free=[0])
    assert [model.actions[a] for a in sub.policy] == ["FP", "NP"]
    with pytest.raises(MemoryBudgetError, match="sub-model"):
        factored_comdp(model, limit=64)
