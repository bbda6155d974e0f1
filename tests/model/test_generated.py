"""The generated family: each model parses, compiles flat or is refused with a typed message."""

from __future__ import annotations

import numpy as np
import pytest

from vigia.belief import BeliefUpdater
from vigia.belief.factored import FactoredFilter, observation_values
from vigia.errors import ConfigError, MemoryBudgetError
from vigia.formats.embedded import generated_model
from vigia.formats.factored import parse_factored
from vigia.model.generated import FAMILY, generated_text


@pytest.mark.parametrize("n", FAMILY)
def test_each_size_compiles_or_is_refused_before_allocating(n):
    model = generated_model(n)
    assert len(model.components) == n
    assert len(model.observation_components) == 7 + n - 7
    if n <= 10:
        assert model.compile().num_states == model.num_states
    else:
        with pytest.raises(MemoryBudgetError, match="over the budget"):
            model.compile()


def test_the_text_reads_back_and_the_smallest_is_the_robot():
    assert generated_model(7).num_states == 128
    text = generated_text(14)
    assert "component: BAT1 : ok low empty" in text and "mCROWD5" in text
    assert parse_factored(text).num_states == generated_model(14).num_states
    with pytest.raises(ConfigError, match="at least 7"):
        generated_text(5)


def test_the_exact_factored_update_equals_flat_on_a_generated_model():
    model = generated_model(10)
    flat = model.compile()
    updater = BeliefUpdater(flat)
    f = FactoredFilter(model, method="exact")
    rng = np.random.default_rng(2)
    b, fb = flat.start.copy(), f.start()
    for _ in range(12):
        a = int(rng.integers(flat.num_actions))
        p = updater.predict(b, a) @ flat.dense_O(a)
        z = int(rng.choice(p.size, p=p / p.sum()))
        b, fb = updater.update(b, a, z), f.update(fb, a, observation_values(model, z))
        np.testing.assert_allclose(fb.joint(), b, atol=1e-12)
