"""The factored updates against the flat exact updater (the independent oracle)."""

from __future__ import annotations

import numpy as np
import pytest

from vigia.belief import BeliefUpdater
from vigia.belief.factored import (
    FactoredFilter,
    JunctionTree,
    flat_observation,
    observation_values,
)
from vigia.errors import ImpossibleObservationError, ModelError, UnknownNameError
from vigia.formats.embedded import robot_factored, robot_model
from vigia.model.factored import (
    AnyOf,
    Component,
    FactoredModel,
    Literal,
    NoisyOr,
    ObservationRule,
    TransitionRule,
)


def _run(model, updater, filters, rng, steps):
    """Drive the flat belief along sampled observations; yield (flat, factored beliefs)."""
    pomdp = updater.model
    belief = pomdp.start.copy()
    beliefs = [f.start() for f in filters]
    for _ in range(steps):
        a = int(rng.integers(pomdp.num_actions))
        p = updater.predict(belief, a) @ pomdp.dense_O(a)
        z = int(rng.choice(p.size, p=p / p.sum()))
        belief = updater.update(belief, a, z)
        values = observation_values(model, z)
        assert flat_observation(model, values) == z
        beliefs = [f.update(b, a, values) for f, b in zip(filters, beliefs, strict=True)]
        yield belief, beliefs


def test_exact_equals_flat_on_the_robot_model():
    model = robot_factored()
    exact = FactoredFilter(model)
    assert exact.method == "exact"
    updater = BeliefUpdater(robot_model())
    for flat, (b,) in _run(model, updater, [exact], np.random.default_rng(1), 150):
        np.testing.assert_allclose(b.joint(), flat, atol=1e-12)


def _random_model(rng: np.random.Generator) -> FactoredModel:
    """3 to 5 components (one three-valued), transitions with conditions on other components,
    noisy-OR and table observations with overrides, as a team might write them."""
    n = int(rng.integers(3, 6))
    comps = [Component(f"C{k}") for k in range(n - 1)] + [Component("M", ("a", "b", "c"))]
    obs = [Component(f"Z{j}") for j in range(3)] + [Component("W", ("x", "y", "w"))]
    actions = ("go", "fix")

    def stochastic(K, rows):
        p = rng.dirichlet(np.ones(K), size=rows)
        return p[0] if rows == 1 else p

    def literal(k):
        c = comps[k]
        if c.is_binary:
            return Literal(c.name, negated=bool(rng.integers(2)))
        return Literal(c.name, c.values[int(rng.integers(1, 3))], negated=bool(rng.integers(2)))

    transitions = []
    for k, c in enumerate(comps):
        K = len(c.values)
        transitions.append(TransitionRule(c.name, None, stochastic(K, K)))
        others = [j for j in range(n) if j != k]
        for _ in range(int(rng.integers(0, 3))):
            j = int(rng.choice(others))
            given = (literal(j),) if rng.random() < 0.6 else (
                AnyOf((literal(j), literal(int(rng.choice(others))))),)
            table = stochastic(K, 1) if rng.random() < 0.3 else stochastic(K, K)
            transitions.append(TransitionRule(c.name, (actions[int(rng.integers(2))],), table,
                                              given))
    observations = []
    for z in obs[:3]:
        causes = tuple((literal(int(k)), float(rng.uniform(0.2, 0.9)))
                       for k in rng.choice(n, size=int(rng.integers(1, 4)), replace=False))
        observations.append(ObservationRule(z.name, None, NoisyOr(float(rng.uniform(0, 0.1)),
                                                                  causes)))
        if rng.random() < 0.5:
            observations.append(ObservationRule(z.name, ("go",), np.array([0.3, 0.7]),
                                                (literal(int(rng.integers(n))),)))
    observations.append(ObservationRule("W", None, stochastic(3, 1)))
    observations.append(ObservationRule("W", None, stochastic(3, 1), (literal(n - 1),)))
    return FactoredModel(
        components=tuple(comps), observation_components=tuple(obs), actions=actions,
        observable={"go": ("Z0", "Z1", "Z2", "W"), "fix": ("Z1", "W")}, discount=0.9,
        transitions=tuple(transitions), observations=tuple(observations),
        start={comps[0].name: [0.3], "M": [0.5, 0.3, 0.2]}, source="<random>")


@pytest.mark.parametrize("seed", range(8))
def test_random_models_exact_and_one_projection_step_equal_flat(seed):
    rng = np.random.default_rng(seed)
    model = _random_model(rng)
    pomdp = model.compile()
    updater = BeliefUpdater(pomdp)
    exact = FactoredFilter(model, method="exact")
    single = [[c.name] for c in model.components]
    projected = FactoredFilter(model, method="projected", clusters=single)
    for flat, (b, _) in _run(model, updater, [exact, projected], rng, 25):
        np.testing.assert_allclose(b.joint(), flat, atol=1e-12)
    # One projected step from a product belief is the exact update's marginals (BK's
    # projection): the junction tree against the flat update of the same product.
    for _ in range(10):
        prior = projected.from_joint(rng.dirichlet(np.ones(pomdp.num_states)))
        a = int(rng.integers(2))
        p = updater.predict(prior.joint(), a) @ pomdp.dense_O(a)
        z = int(rng.choice(p.size, p=p / p.sum()))
        got = projected.update(prior, a, observation_values(model, z))
        want = projected.from_joint(updater.update(prior.joint(), a, z))
        for g, w in zip(got.tables, want.tables, strict=True):
            np.testing.assert_allclose(g, w, atol=1e-12)


def test_junction_tree_marginals_on_a_loop():
    """A cycle of pairwise tables needs a fill-in edge: marginals still exact."""
    rng = np.random.default_rng(3)
    scopes = [(0, 1), (1, 2), (2, 3), (0, 3), (1,)]
    tables = [rng.random((2, 2)), rng.random((2, 3)), rng.random((3, 2)), rng.random((2, 2)),
              rng.random(2)]
    tree = JunctionTree([2, 2, 3, 2], scopes)
    cliques, total = tree.calibrate(tables, sorted(set(tree.home)))
    joint = np.einsum("ab,bc,cd,ad,b->abcd", *tables)
    assert total == pytest.approx(joint.sum())
    for i in set(tree.home):
        clique = tree.cliques[i]
        want = joint.sum(axis=tuple(v for v in range(4) if v not in clique))
        np.testing.assert_allclose(cliques[i], want)


def test_projection_error_on_the_robot_model_stays_small():
    """Boyen-Koller keeps the error bounded. Measured on the robot model (random actions,
    observations drawn from the exact belief, 300 steps, seeds 0 to 9): the largest error of a
    component's marginal was 0.0017 to 0.081 by run, the mean 3e-4; here seeds 0 to 2, 200
    steps: largest below 0.01, mean below 1e-3."""
    model = robot_factored()
    filters = [FactoredFilter(model, method="exact"), FactoredFilter(model, method="projected")]
    updater = BeliefUpdater(robot_model())
    errors = []
    for seed in range(3):
        for _, (exact, projected) in _run(model, updater, filters, np.random.default_rng(seed),
                                          200):
            want, got = filters[0].marginals(exact), filters[1].marginals(projected)
            errors.append(max(abs(got[k] - want[k]) for k in want))
    assert max(errors) < 0.01
    assert np.mean(errors) < 1e-3


def test_impossible_observation_is_a_typed_error():
    model = robot_factored()
    f = FactoredFilter(model, method="projected")
    with pytest.raises(ImpossibleObservationError, match="BO"):
        f.update(f.start(), "FP", ["BO"])  # BO is not observable under FP (eq. 5)
    with pytest.raises(UnknownNameError, match="EPS"):
        f.update(f.start(), "FP", ["EPX"])


def test_names_marginals_and_top_states():
    model = robot_factored()
    f = FactoredFilter(model, method="projected")
    b = f.update(f.start(), "FP", ["EPM"])
    flat = BeliefUpdater(robot_model()).update(robot_model().start, "FP", "EPM")
    top = f.top(b, 3)
    assert [name for name, _ in top] == [robot_model().states[s]
                                        for s in np.argsort(-flat, kind="stable")[:3]]
    assert list(f.marginals(b)) == ["NNP", "HP", "RT", "PP", "WD", "LST", "NNA"]
    assert "Boyen-Koller" in f.describe() and "exact" in FactoredFilter(model).describe()


def test_a_rule_naming_nominal_on_many_components_is_refused():
    comps = tuple(Component(f"C{k}") for k in range(24))
    model = FactoredModel(comps, (), ("go",), {}, 0.9, transitions=(
        TransitionRule("C0", None, np.array([[0.9, 0.1], [0.0, 1.0]]), (Literal(None),)),))
    with pytest.raises(ModelError, match="nominal"):
        FactoredFilter(model)


def test_past_the_clique_limit_likelihoods_are_conditioned_on_one_at_a_time():
    """The fallback (assumed-density filtering) against the junction tree's projection, on
    strong evidence (EPM, EPM+LD, none, EPS under FP): from the nominal start (a product) the
    tree's first step is exact, the fallback's is not (measured 0.0024); after four steps both
    lose what the clusters cannot hold (measured 0.16 by the tree, 0.11 by the fallback)."""
    model = robot_factored()
    exact, tree = FactoredFilter(model, method="exact"), FactoredFilter(model, method="projected")
    sequential = FactoredFilter(model, method="projected", clique_limit=8)
    assert "one at a time" in sequential.describe() and "one at a time" not in tree.describe()
    filters = (exact, tree, sequential)
    beliefs = [f.start() for f in filters]
    errors = []
    for fired in (["EPM"], ["EPM", "LD"], [], ["EPS"]):
        beliefs = [f.update(b, "FP", fired) for f, b in zip(filters, beliefs, strict=True)]
        want, *got = (f.marginals(b) for f, b in zip(filters, beliefs, strict=True))
        errors.append([max(abs(g[k] - want[k]) for k in want) for g in got])
    assert errors[0][0] < 1e-12 and 0 < errors[0][1] < 0.01
    assert max(max(e) for e in errors) < 0.2
    assert all(abs(t.sum() - 1) < 1e-12 for t in beliefs[2].tables)
