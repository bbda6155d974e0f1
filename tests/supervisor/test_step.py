"""The one supervision step: what it returns, the order it calls the decisor in, and the
simulator's batched path against it, episode by episode."""

import warnings

import numpy as np
import pytest

from vigia.belief import BeliefUpdater
from vigia.decision import Decision, Decisor, make_decisor
from vigia.formats import load_model
from vigia.sim import CommonDraws, RoundRobinRecovery, Simulator, StepRewards, standard_starts
from vigia.sim.events import RowSampler
from vigia.solvers import solve
from vigia.supervisor.step import step


class Recording(Decisor):
    """Acts FP and writes down the order of its calls."""

    name = "RECORDING"

    def __init__(self, model):
        self.action, self.calls = model.action_index("FP"), []

    def decide(self, belief):
        self.calls.append(("decide", float(belief.sum())))
        return Decision(self.action, self.name, "always FP")

    def observe(self, action, observation):
        self.calls.append(("observe", action, observation))


@pytest.fixture(scope="module")
def robot():
    return load_model("robot")


def test_a_step_updates_lets_the_decisor_observe_then_decides(robot):
    decisor, updater = Recording(robot), BeliefUpdater(robot)
    fp, epm = robot.action_index("FP"), robot.observation_index("EPM")
    done = step(updater, decisor, robot.start, fp, epm)
    assert np.array_equal(done.belief, updater.update(robot.start, fp, epm))
    assert done.observation == epm and done.impossible is None
    assert decisor.calls == [("observe", fp, epm), ("decide", pytest.approx(1.0))]
    assert done.decision.action == fp


def test_no_observation_predicts_and_the_decisor_observes_nothing(robot):
    decisor, updater = Recording(robot), BeliefUpdater(robot)
    fp = robot.action_index("FP")
    done = step(updater, decisor, robot.start, fp, None)
    assert np.array_equal(done.belief, updater.predict(robot.start, fp))
    assert done.observation is None and done.impossible is None
    assert [c[0] for c in decisor.calls] == ["decide"]


def test_an_impossible_observation_is_reported_not_warned(robot):
    decisor, updater = Recording(robot), BeliefUpdater(robot)
    go, epm = robot.action_index("GO"), robot.observation_index("EPM")  # monitors run in FP only
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        done = step(updater, decisor, robot.start, go, epm)
    assert np.array_equal(done.belief, updater.predict(robot.start, go))
    assert "observation 'EPM' has probability 0 after action 'GO'" in done.impossible


def episode_by_episode(model, decisor, start, draws, horizon):
    """The returns of ``draws``'s episodes, each run alone through :func:`step` on the
    simulator's own random numbers."""
    updater, rewards = BeliefUpdater(model), StepRewards(model)
    transitions, observations = RowSampler(model.T), RowSampler(model.O)
    S = model.num_states
    stream = draws.uniforms(list(range(draws.num_blocks)))
    first = next(stream)
    per_step = [next(stream) for _ in range(horizon)]
    returns = np.zeros(draws.episodes)
    for i in range(draws.episodes):
        state = min(int(np.searchsorted(np.cumsum(start.state), first[i], side="right")), S - 1)
        belief = start.belief.copy()
        decisor.reset()
        action = decisor.decide(belief).action
        weight = 1.0
        for t in range(horizon):
            u = per_step[t][i]
            nxt = int(transitions.sample(np.array([action * S + state]), u[None, 0])[0])
            z = int(observations.sample(np.array([action * S + nxt]), u[None, 1])[0])
            returns[i] += weight * float(rewards(np.array([action]), np.array([state]),
                                                 np.array([nxt]), np.array([z]))[0])
            weight *= model.discount
            done = step(updater, decisor, belief, action, z)
            belief, action, state = done.belief, done.decision.action, nxt
    return returns


@pytest.mark.parametrize("name", ["QMDP", "D-MLS", "ROUND-ROBIN"])
def test_the_simulators_batched_path_is_the_step_function(robot, name):
    mdp = solve(robot, "comdp")
    if name == "ROUND-ROBIN":
        decisor = RoundRobinRecovery(robot, nominal="FP", recoveries=("NP", "MA", "RL", "GO"),
                                     give_up="GU", quiet="none")
    else:
        decisor = make_decisor(name, robot, mdp=mdp, threshold=0.3 if "-" in name else None)
    draws, horizon = CommonDraws(7, 40), 12
    for start in standard_starts(robot).values():
        batched = Simulator(robot, horizon=horizon).run(decisor, start, draws)
        alone = episode_by_episode(robot, decisor, start, draws, horizon)
        np.testing.assert_allclose(batched, alone, rtol=0, atol=1e-9)
