import numpy as np
import pytest

from vigia.errors import VigiaError
from vigia.sim import Omniscient
from vigia.solvers import solve


def test_omni_acts_by_the_comdp_policy_in_the_true_state(tiger_model):
    model = tiger_model
    omni = Omniscient(model, solve(model, "comdp"))
    # tiger-left (0): open the right door (2); tiger-right (1): open the left one (1).
    assert omni.act_batch(np.array([0, 1])).tolist() == [2, 1]
    assert not hasattr(omni, "decide")


def test_omni_checks_the_true_states(tiger_model):
    model = tiger_model
    omni = Omniscient(model, solve(model, "comdp"))
    with pytest.raises(VigiaError, match=r"true states must lie in 0\.\.1"):
        omni.act_batch(np.array([0, 2]))
    with pytest.raises(VigiaError, match="true states"):
        omni.act_batch(np.array([0, -1]))
