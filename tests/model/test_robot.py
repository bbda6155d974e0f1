"""The embedded robot model: sizes, names, consistency, and the paper's behaviour under MLS."""

from __future__ import annotations

import numpy as np

from vigia.model.pomdp import consistency_problems
from vigia.model.robot import robot_factored, robot_model

TABLE1 = ("NNP", "HP", "RT", "PP", "WD", "LST", "NNA")
TABLE3 = ("EPS", "EPM", "LD", "SD", "BO", "ALT")


def test_robot_model_is_128_by_7_by_64_and_consistent():
    model = robot_model()
    assert (model.num_states, model.num_actions, model.num_observations) == (128, 7, 64)
    assert model.actions == ("FP", "NP", "RL", "GO", "MA", "SH", "GU")
    assert model.discount == 0.85
    assert consistency_problems(model) == []
    assert model.states[0] == "nominal" and model.observations[0] == "none"
    np.testing.assert_array_equal(model.start, np.eye(128)[0])


def test_names_follow_the_order_of_tables_1_and_3():
    model = robot_model()
    assert tuple(c.name for c in robot_factored().components) == TABLE1
    assert model.states[-1] == "_".join(TABLE1)
    assert model.observations[-1] == "_".join(TABLE3)
    assert "RT_PP" in model.states and "EPS_LD" in model.observations


def test_robot_model_is_cached():
    assert robot_model() is robot_model()
