"""Decisors on factored beliefs against the flat decisors on the same beliefs."""

from __future__ import annotations

import numpy as np
import pytest

from vigia.belief import BeliefUpdater
from vigia.belief.factored import FactoredFilter, observation_values
from vigia.core.alpha import AlphaVectors
from vigia.decision import solved_decisor
from vigia.decision.factored import make_factored_decisor
from vigia.errors import ConfigError, UnknownNameError
from vigia.formats.embedded import generated_model, robot_factored, robot_model


def _beliefs(steps=60, seed=0):
    model, flat = robot_factored(), robot_model()
    f = FactoredFilter(model, method="exact")
    updater = BeliefUpdater(flat)
    rng = np.random.default_rng(seed)
    b, fb = flat.start.copy(), f.start()
    for _ in range(steps):
        a = int(rng.integers(flat.num_actions))
        p = updater.predict(b, a) @ flat.dense_O(a)
        z = int(rng.choice(p.size, p=p / p.sum()))
        b, fb = updater.update(b, a, z), f.update(fb, a, observation_values(model, z))
        yield f, b, fb


@pytest.mark.parametrize("name", ["MLS", "QMDP", "POLICY"])
def test_exact_factored_decisions_equal_flat(name):
    flat_model = robot_model()
    rng = np.random.default_rng(5)
    alpha = AlphaVectors(rng.integers(7, size=9), rng.normal(size=(9, 128)))
    flat = solved_decisor(name, flat_model, alpha=alpha if name == "POLICY" else None)
    factored = None
    for f, b, fb in _beliefs():
        factored = factored or make_factored_decisor(name, f, alpha=alpha)
        assert factored.decide(fb).action == flat.decide(b).action


def test_past_the_value_limit_mls_uses_the_sub_model_and_qmdp_says_it_falls_back():
    model = generated_model(22)
    f = FactoredFilter(model)
    assert f.method == "projected"
    mls = make_factored_decisor("MLS", f)
    b = f.start()
    assert "sub-model" in mls.decide(b).reason and model.actions[mls.decide(b).action] == "FP"
    blocked = f.update(b, "FP", ["EPM", "LD"])
    blocked = f.update(blocked, "FP", ["EPM", "LD", "EPS"])
    decision = make_factored_decisor("QMDP", f).decide(blocked)
    assert decision.reason.startswith("QMDP's values do not fit")
    with pytest.raises(UnknownNameError):
        make_factored_decisor("AV", f)
    with pytest.raises(ConfigError, match="alpha"):
        make_factored_decisor("POLICY", f)
