"""The factored compiler against a brute-force computation, and its checks of malformed models."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from vigia.errors import MemoryBudgetError, ModelError
from vigia.model.factored import (
    BINARY,
    AnyOf,
    Component,
    FactoredModel,
    Literal,
    NoisyOr,
    ObservationRule,
    RewardRule,
    TransitionRule,
)
from vigia.model.pomdp import WILDCARD, consistency_problems

ACTIONS = ("go", "fix", "wait")
BINARY_LAW = np.array([0.5, 0.5])


def _random_distribution(rng: np.random.Generator, *shape: int) -> np.ndarray:
    p = rng.random(shape) + 0.05
    return p / p.sum(axis=-1, keepdims=True)


def _random_literal(rng: np.random.Generator, comps: tuple[Component, ...]) -> Literal | AnyOf:
    if rng.random() < 0.15:
        return AnyOf((_one_literal(rng, comps), _one_literal(rng, comps)))
    return _one_literal(rng, comps)


def _one_literal(rng: np.random.Generator, comps: tuple[Component, ...]) -> Literal:
    if rng.random() < 0.1:
        return Literal(None, negated=bool(rng.random() < 0.5))
    comp = comps[rng.integers(len(comps))]
    value = comp.values[rng.integers(len(comp.values))]
    return Literal(comp.name, value, negated=bool(rng.random() < 0.3))


def _random_model(seed: int) -> FactoredModel:
    """Binary and multi-valued components, conditions, resets, noisy-OR, tables, rewards."""
    rng = np.random.default_rng(seed)
    comps = (Component("A"), Component("B", ("lo", "mid", "hi")), Component("C"))
    obs = (Component("X"), Component("Y", ("p", "q", "r")), Component("W"))
    observable = {"go": ("X", "Y"), "fix": ("W", "X")}

    def actions() -> tuple[str, ...] | None:
        return None if rng.random() < 0.3 else (ACTIONS[rng.integers(3)],)

    transitions = []
    for _ in range(8):
        comp = comps[rng.integers(3)]
        K = len(comp.values)
        table = _random_distribution(rng, K) if rng.random() < 0.3 else _random_distribution(
            rng, K, K)
        given = tuple(_random_literal(rng, comps) for _ in range(rng.integers(0, 3)))
        transitions.append(TransitionRule(comp.name, actions(), table, given))
    observations = [
        ObservationRule("X", None, NoisyOr(0.05, ((Literal("A"), 0.7),
                                                  (Literal("B", "hi"), 0.4)))),
        ObservationRule("Y", ("go",), _random_distribution(rng, 3)),
        ObservationRule("Y", ("go",), _random_distribution(rng, 3), (Literal("C"),)),
        ObservationRule("W", ("fix",), np.array([0.3, 0.7])),
        ObservationRule("W", ("fix",), np.array([0.9, 0.1]), (Literal("A", negated=True),)),
        ObservationRule("X", ("fix",), NoisyOr(0.0, ((Literal("C"), 0.5),)),
                        (Literal("B", "lo", negated=True),)),
    ]
    rewards = [
        RewardRule(actions(), float(rng.normal()),
                   tuple(_random_literal(rng, comps) for _ in range(rng.integers(0, 2))),
                   tuple(_random_literal(rng, comps) for _ in range(rng.integers(0, 2))))
        for _ in range(6)
    ]
    return FactoredModel(comps, obs, ACTIONS, observable, 0.9, tuple(transitions),
                         tuple(observations), tuple(rewards),
                         start={"A": [0.3], "B": [0.2, 0.5, 0.3]})


def _holds(tests, state: dict[str, str]) -> bool:
    for test in tests:
        if isinstance(test, AnyOf):
            if not any(_holds((lit,), state) for lit in test.literals):
                return False
            continue
        lit = test
        if lit.component is None:
            hit = all(v in ("false", "lo") for v in state.values())
        else:
            hit = state[lit.component] == lit.value
        if hit == lit.negated:
            return False
    return True


def _brute_force(model: FactoredModel):
    """T, O and R(a, s, s') by enumerating every joint state, one component at a time."""
    comps, obs = model.components, model.observation_components
    states = [dict(zip([c.name for c in comps], vals, strict=True)) for vals in
              _little_endian([c.values for c in comps])]
    observations = [dict(zip([c.name for c in obs], vals, strict=True)) for vals in
                    _little_endian([c.values for c in obs])]
    S, Z, A = len(states), len(observations), len(model.actions)
    T, O, R = np.zeros((A, S, S)), np.zeros((A, S, Z)), np.zeros((A, S, S))
    for a, action in enumerate(model.actions):
        for i, s in enumerate(states):
            for j, s2 in enumerate(states):
                p = 1.0
                for comp in comps:
                    law = None
                    for rule in model.transitions:
                        if rule.component == comp.name and (
                                rule.actions is None or action in rule.actions) and _holds(
                                rule.given, s):
                            law = rule.table
                    before = comp.values.index(s[comp.name])
                    after = comp.values.index(s2[comp.name])
                    if law is None:
                        p *= float(before == after)
                    else:
                        p *= law[before, after] if law.ndim == 2 else law[after]
                T[a, i, j] = p
                R[a, i, j] = sum(r.value for r in model.rewards
                                 if (r.actions is None or action in r.actions)
                                 and _holds(r.start, s) and _holds(r.end, s2))
            for k, z in enumerate(observations):
                p = 1.0
                for comp in obs:
                    value = comp.values.index(z[comp.name])
                    if comp.name not in model.observable.get(action, ()):
                        p *= float(value == 0)
                        continue
                    dist = None
                    for rule in model.observations:
                        if rule.component == comp.name and (
                                rule.actions is None or action in rule.actions) and _holds(
                                rule.given, s):
                            if isinstance(rule.law, NoisyOr):
                                quiet = 1 - rule.law.leak
                                for cause, q in rule.law.causes:
                                    quiet *= (1 - q) if _holds((cause,), s) else 1.0
                                dist = np.array([quiet, 1 - quiet])
                            else:
                                dist = rule.law
                    p *= dist[value]
                O[a, i, k] = p
    return T, O, R


def _little_endian(values):
    return [tuple(reversed(combo)) for combo in itertools.product(*reversed(values))]


def _cassandra_reward(model, a: int, s: int, s2: int) -> float:
    """R(a, s, s', z) from the compiled entries, last matching entry wins (z is not used)."""
    value = 0.0
    for ra, rs, rs2, _, v in model.rewards.rows():
        if ra in (a, WILDCARD) and rs in (s, WILDCARD) and rs2 in (s2, WILDCARD):
            value = v
    return value


@pytest.mark.parametrize("seed", range(4))
def test_compile_matches_brute_force(seed):
    factored = _random_model(seed)
    model = factored.compile()
    T, O, R = _brute_force(factored)
    assert consistency_problems(model) == []
    for a in range(len(ACTIONS)):
        np.testing.assert_allclose(model.dense_T(a), T[a], atol=1e-12)
        np.testing.assert_allclose(model.dense_O(a), O[a], atol=1e-12)
        for s, s2 in itertools.product(range(model.num_states), repeat=2):
            assert _cassandra_reward(model, a, s, s2) == pytest.approx(R[a, s, s2])
    np.testing.assert_allclose(model.R, np.einsum("ast,ast->as", T, R), atol=1e-12)


def test_names_and_start_of_a_mixed_model():
    factored = _random_model(0)
    model = factored.compile()
    assert model.num_states == 12 and model.num_observations == 12
    assert model.states[:4] == ("nominal", "A", "B-mid", "A_B-mid")
    assert model.states[-1] == "A_B-hi_C"
    assert model.observations[0] == "none" and "X_Y-q_W" in model.observations
    start = model.start.reshape(2, 3, 2)  # C, B, A (the first component least significant)
    np.testing.assert_allclose(start[0].T, np.outer([0.7, 0.3], [0.2, 0.5, 0.3]))
    assert start[1].sum() == 0.0


def test_start_forms_and_caching():
    base = _random_model(1)
    uniform = FactoredModel(base.components, base.observation_components, base.actions,
                            base.observable, 0.9, base.transitions, base.observations,
                            start="uniform")
    np.testing.assert_allclose(uniform.compile().start, np.full(12, 1 / 12))
    nominal = FactoredModel(base.components, base.observation_components, base.actions,
                            base.observable, 0.9, base.transitions, base.observations)
    assert nominal.compile().start[0] == 1.0
    assert nominal.compile() is nominal.compile()


def test_persistence_is_the_default():
    model = FactoredModel((Component("A"), Component("B")), (), ("a",), {}, 1.0).compile()
    np.testing.assert_array_equal(model.dense_T(0), np.eye(4))
    np.testing.assert_array_equal(model.dense_O(0), np.ones((4, 1)))
    assert model.observations == ("none",)


def test_stated_numbers_count_every_rule():
    factored = _random_model(2)
    stated = (1 + sum(r.table.size for r in factored.transitions) + (1 + 2) + 3 + 3 + 2 + 2
              + (1 + 1) + len(factored.rewards) + 1 + 3)
    assert factored.stated_numbers() == stated
    assert factored.flat_numbers() == 12 * 3 * 12 + 12 * 3 * 12


def _model(**changes):
    fields = dict(components=(Component("A"),), observation_components=(Component("X"),),
                  actions=("a",), observable={"a": ("X",)}, discount=0.9,
                  observations=(ObservationRule("X", None, np.array([0.5, 0.5])),))
    fields.update(changes)
    return FactoredModel(**fields)


@pytest.mark.parametrize(("changes", "message"), [
    ({"components": (Component("A"), Component("A"))}, "declared twice"),
    ({"components": (Component("A_B"),)}, "may not contain '_'"),
    ({"components": (Component("nominal"),)}, "may not contain '_'"),
    ({"components": (Component("A", ("x",)),)}, "two or more distinct values"),
    ({"discount": 1.5}, "discount 1.5"),
    ({"observable": {"b": ("X",)}}, "unknown action 'b'"),
    ({"observable": {"a": ("Y",)}}, "unknown observation component 'Y'"),
    ({"transitions": (TransitionRule("Q", None, np.eye(2)),)}, "unknown state component 'Q'"),
    ({"transitions": (TransitionRule("A", ("b",), np.eye(2)),)}, "unknown action 'b'"),
    ({"transitions": (TransitionRule("A", None, np.eye(3)),)}, "needs 2 or 2x2 numbers"),
    ({"transitions": (TransitionRule("A", None, np.array([[0.5, 0.6], [0, 1]])),)},
     "each row must sum to 1"),
    ({"transitions": (TransitionRule("A", None, np.array([1.5, -0.5])),)}, "in [0, 1]"),
    ({"transitions": (TransitionRule("A", None, np.eye(2), (Literal("A", "maybe"),)),)},
     "A has no value 'maybe'"),
    ({"transitions": (TransitionRule("A", None, np.eye(2), (Literal("Z"),)),)},
     "unknown state component 'Z'"),
    ({"observations": (ObservationRule("X", None, np.array([0.2, 0.2])),)},
     "each row must sum to 1"),
    ({"observations": (ObservationRule("X", None, np.array([1.0])),)}, "needs 2 numbers"),
    ({"observable": {"a": ()}, "observations": (ObservationRule("X", ("a",), BINARY_LAW),)},
     "X is not observable under a"),
    ({"observation_components": (Component("X", ("p", "q", "r")),),
      "observations": (ObservationRule("X", None, NoisyOr(0.1, ())),)},
     "noisy-OR needs a binary component"),
    ({"observations": (ObservationRule("X", None, NoisyOr(1.2, ())),)}, "in [0, 1]"),
    ({"observations": (ObservationRule("X", None, NoisyOr(0.1, ((Literal("A"), 2.0),))),)},
     "cause A"),
    ({"rewards": (RewardRule(("b",), 1.0),)}, "unknown action 'b'"),
    ({"rewards": (RewardRule(None, float("nan")),)}, "not finite"),
    ({"start": "random"}, "expected nominal or uniform or marginals"),
    ({"start": {"Q": [0.5]}}, "unknown state component 'Q'"),
    ({"start": {"A": [0.5, 0.2, 0.3]}}, "A needs 2 numbers"),
    ({"start": {"A": [1.5]}}, "in [0, 1]"),
    ({"actions": ()}, "no state component or no action"),
])
def test_malformed_models_are_refused_with_the_reason(changes, message):
    with pytest.raises(ModelError, match="invalid factored model") as info:
        _model(**changes)
    assert message in str(info.value)



def test_an_observable_component_without_a_rule_is_an_error_at_compile():
    model = _model(observations=(ObservationRule("X", None, BINARY_LAW, (Literal("A"),)),))
    with pytest.raises(ModelError, match=r"X is observable under a but no observation rule "
                                         r"covers the next state 'nominal'"):
        model.compile()


def test_binary_values():
    assert Component("A").values == BINARY
    assert Component("A").label(1) == "A" and Component("A").label(0) is None
    assert Component("B", ("lo", "hi")).label(1) == "B-hi"
    assert str(Literal("A", negated=True)) == "!A"
    assert str(Literal("B", "hi", negated=True)) == "B!=hi"
    assert str(Literal(None)) == "nominal"
    assert str(AnyOf((Literal("A"), Literal(None, negated=True)))) == "A|!nominal"


def test_a_model_too_large_for_the_memory_budget_is_refused_before_allocating():
    big = FactoredModel(tuple(Component(f"C{i}") for i in range(30)), (), ("a",), {}, 0.5)
    with pytest.raises(MemoryBudgetError, match=r"1073741824 joint states x 1 actions x 1 "
                                                r"observations need .* merge or drop"):
        big.compile()
    with pytest.raises(MemoryBudgetError, match="over the budget"):
        _random_model(0).compile(memory_budget=1000)
