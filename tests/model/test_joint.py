"""Joint names read back as components, on the robot model and on a multi-valued one."""

from __future__ import annotations

import numpy as np
import pytest

from vigia.errors import UnknownNameError
from vigia.formats.embedded import robot_model
from vigia.model.factored import Component, FactoredModel
from vigia.model.joint import (
    component_marginals,
    observation_components,
    observation_index,
    state_components,
)


def test_state_components_of_robot_states():
    model = robot_model()
    assert state_components(model, 0) == frozenset()
    assert state_components(model, model.state_index("RT_PP")) == {"RT", "PP"}


def test_observation_index_accepts_any_order_and_round_trips():
    model = robot_model()
    assert observation_index(model, []) == model.observation_index("none") == 0
    assert observation_index(model, ["LD", "EPS"]) == model.observation_index("EPS_LD")
    for z in range(model.num_observations):
        assert observation_index(model, observation_components(model, z)) == z


def test_unknown_observation_components_say_what_exists():
    with pytest.raises(UnknownNameError, match="unknown observation 'EPX'"):
        observation_index(robot_model(), ["EPX"])


def test_component_marginals_sum_the_belief_over_states_holding_each_component():
    model = robot_model()
    belief = np.zeros(model.num_states)
    belief[model.state_index("RT_PP")] = 0.5
    belief[model.state_index("PP")] = 0.3
    belief[model.state_index("nominal")] = 0.2
    marginals = component_marginals(model, belief)
    assert list(marginals) == ["NNP", "HP", "RT", "PP", "WD", "LST", "NNA"]
    assert marginals["PP"] == pytest.approx(0.8)
    assert marginals["RT"] == pytest.approx(0.5)
    assert marginals["NNP"] == 0.0


def test_multi_valued_labels_are_components_of_their_own():
    model = FactoredModel((Component("A"), Component("bat", ("ok", "low", "empty"))), (),
                          ("a",), {}, 0.9, start={"bat": [0.5, 0.3, 0.2]}).compile()
    assert state_components(model, model.state_index("A_bat-low")) == {"A", "bat-low"}
    assert component_marginals(model, model.start) == pytest.approx(
        {"A": 0.0, "bat-low": 0.3, "bat-empty": 0.2})
