"""The event simulator: common random numbers, seeds, the horizon, and exact values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vigia.decision import solved_decisor
from vigia.errors import ConfigError
from vigia.formats import load_model
from vigia.sim.baselines import ConstantAction, ObservingDecisor
from vigia.sim.events import BLOCK, CommonDraws
from vigia.sim.oracle import Omniscient
from vigia.sim.simulator import Simulator, Start, horizon_for, standard_starts
from vigia.solvers.mdp import value_iteration
from vigia.solvers.pointbased import solve


def test_two_identical_decisors_meet_the_same_events(tiger_model) -> None:
    sim = Simulator(tiger_model)
    start = standard_starts(tiger_model)["random"]
    draws = CommonDraws(11, 300)
    first = sim.run(solved_decisor("QMDP", tiger_model), start, draws)
    second = sim.run(solved_decisor("QMDP", tiger_model), start, draws)
    assert np.array_equal(first, second)
    assert np.unique(first).size > 1  # the episodes differ among themselves


def test_a_seed_reproduces_and_another_seed_differs(tiger_model) -> None:
    sim = Simulator(tiger_model)
    decisor = solved_decisor("MLS", tiger_model)
    start = standard_starts(tiger_model)["random"]
    a = sim.run(decisor, start, CommonDraws(5, 200))
    assert np.array_equal(a, sim.run(decisor, start, CommonDraws(5, 200)))
    assert not np.array_equal(a, sim.run(decisor, start, CommonDraws(6, 200)))


def test_returns_do_not_depend_on_how_episodes_are_chunked(tiger_model) -> None:
    sim = Simulator(tiger_model)
    decisor = solved_decisor("QMDP", tiger_model)
    start = standard_starts(tiger_model)["random"]
    draws = CommonDraws(2, 2 * BLOCK + 10)
    together = sim.run(decisor, start, draws)
    sim._chunk_blocks = 1
    assert np.array_equal(together, sim.run(decisor, start, draws))
    assert np.array_equal(together[:BLOCK], sim.run(decisor, start, CommonDraws(2, BLOCK)))


def test_an_observing_decisor_that_reads_beliefs_gets_one_row_per_episode(tiger_model) -> None:
    """Episodes that share a belief are decided together, except for a decisor with memory per
    episode: it gets every episode's belief, and acts as the same decisor without memory."""
    inner = solved_decisor("QMDP", tiger_model)

    class Observing(ObservingDecisor):
        name = "QMDP+"

        def decide(self, belief):
            return inner.decide(belief)

        def decide_batch(self, beliefs):
            assert len(beliefs) == self.size
            return inner.decide_batch(beliefs)

        def start_batch(self, size: int) -> None:
            self.size, self.seen = size, 0

        def observe_batch(self, actions, observations) -> None:
            assert actions.shape == observations.shape == (self.size,)
            self.seen += 1

    sim = Simulator(tiger_model, horizon=20)
    start = standard_starts(tiger_model)["random"]
    draws = CommonDraws(7, 300)
    observing = Observing()
    assert np.array_equal(sim.run(observing, start, draws), sim.run(inner, start, draws))
    assert observing.seen == 20


@pytest.mark.parametrize(("discount", "max_abs", "tolerance"),
                         [(0.85, 100.0, 0.01), (0.95, 10.0, 0.01), (0.5, 1.0, 1e-6)])
def test_the_horizon_is_the_shortest_with_the_tail_below_tolerance(
        discount: float, max_abs: float, tolerance: float) -> None:
    H = horizon_for(discount, max_abs, tolerance)
    tail = discount**H * max_abs / (1 - discount)
    assert tail <= tolerance < discount ** (H - 1) * max_abs / (1 - discount)


def test_the_simulated_tail_bound_holds(tiger_model) -> None:
    sim = Simulator(tiger_model, tolerance=0.05)
    assert sim.tail_bound <= 0.05
    assert sim.tail_bound == pytest.approx(0.95**sim.horizon * 100 / 0.05)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"tolerance": 0.0}, "tolerance must be positive"),
    ({"horizon": 0}, "at least 1 step"),
])
def test_bad_horizon_settings_are_errors(tiger_model, kwargs, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        Simulator(tiger_model, **kwargs)


def test_a_horizon_too_long_to_simulate_must_be_asked_for() -> None:
    with pytest.raises(ConfigError, match=r"needs 1,\d{3},\d{3} steps .* give a horizon"):
        horizon_for(0.99999, 10.0, 0.01)


@pytest.mark.parametrize(("state", "belief", "message"), [
    ([1.0, 0.0, 0.0], [0.5, 0.5], r"'bad': its state has shape \(3,\); .* the 2 states of <tiger>"),
    ([0.5, 0.5], [0.5, 0.3], "its belief has entries summing to 0.8"),
    ([1.5, -0.5], [0.5, 0.5], "its state has negative or non-finite entries"),
    ([0.5, 0.5], [np.nan, 1.0], "its belief has negative or non-finite entries"),
])
def test_a_start_that_is_no_distribution_is_refused(tiger_model, state, belief, message) -> None:
    start = Start("bad", np.array(state), np.array(belief))
    with pytest.raises(ConfigError, match=message):
        Simulator(tiger_model).run(solved_decisor("MLS", tiger_model), start, CommonDraws(0, 5))


def test_discount_one_needs_a_horizon(make_random_model) -> None:
    model = make_random_model(1, discount=1.0)
    with pytest.raises(ConfigError, match="give a horizon"):
        Simulator(model)
    sim = Simulator(model, horizon=5)
    assert sim.horizon == 5 and math.isinf(sim.tail_bound)


@pytest.mark.parametrize("sparse", [False, True])
def test_mean_return_of_a_fixed_action_is_its_exact_value(make_random_model, sparse) -> None:
    model = make_random_model(3)
    if sparse:
        model = model.with_storage("sparse")
    sim = Simulator(model, tolerance=1e-4)
    start = standard_starts(model)["random"]
    action = ConstantAction(model, "a0")
    returns = sim.run(action, start, CommonDraws(9, 20_000))
    T, R, g = model.dense_T(0), model.R[0], model.discount
    value = np.linalg.solve(np.eye(model.num_states) - g * T, R)
    ci = 1.96 * returns.std(ddof=1) / math.sqrt(returns.size)
    assert abs(returns.mean() - start.state @ value) < ci + sim.tail_bound


def test_omni_is_best_on_average(tiger_model) -> None:
    sim = Simulator(tiger_model)
    draws = CommonDraws(4, 500)
    for start in standard_starts(tiger_model).values():
        omni = sim.run(Omniscient(tiger_model, value_iteration(tiger_model)), start,
                       draws).mean()
        for name in ("MLS", "AV", "QMDP", "D-QMDP", "A-MLS"):
            kwargs = {"threshold": 0.3} if "-" in name else {}
            other = sim.run(solved_decisor(name, tiger_model, **kwargs), start, draws).mean()
            assert omni >= other


def test_starts(robot_like_model, tiger_model) -> None:
    starts = standard_starts(robot_like_model)
    assert starts["nominal"].state.tolist() == [1.0, 0.0]
    assert starts["nominal"].belief.tolist() == [1.0, 0.0]
    assert starts["random"].state.tolist() == [0.5, 0.5]
    assert np.array_equal(starts["random"].belief, robot_like_model.start)
    assert starts["model"].state is starts["model"].belief is robot_like_model.start
    known = type(tiger_model)(*(getattr(tiger_model, f) for f in
                                ("states", "actions", "observations", "discount")),
                              np.array([1.0, 0.0]), tiger_model.T, tiger_model.O,
                              tiger_model.rewards)
    assert standard_starts(known)["random"].belief.tolist() == [0.5, 0.5]


def test_a_solved_policy_earns_the_published_value_of_rocksample(corpus_dir) -> None:
    """RockSample_4_4: SARSOP's converged value of the start belief is 17.9245 (index.tsv)."""
    model = load_model(corpus_dir / "RockSample_4_4.pomdp")
    found = solve(model, time_limit=10, rng=np.random.default_rng(0))
    assert found.converged
    sim = Simulator(model, tolerance=1e-3)
    policy = solved_decisor("POLICY", model, alpha=found.alpha)
    returns = sim.run(policy, standard_starts(model)["model"], CommonDraws(0, 2000))
    ci = 1.96 * returns.std(ddof=1) / math.sqrt(returns.size)
    assert abs(returns.mean() - 17.9245) < ci + sim.tail_bound
