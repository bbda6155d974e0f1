"""The decisors on the paper's robot model (B's embedded model)."""

import numpy as np
import pytest

from vigia.belief import BeliefUpdater
from vigia.decision import STRATEGIES, make_decisor
from vigia.formats import load_model
from vigia.solvers.mdp import value_iteration

NAMES = [s for s in STRATEGIES if s != "POLICY"]


@pytest.fixture(scope="module")
def robot():
    model = load_model("robot")
    return model, value_iteration(model)


def visited_beliefs(model, count: int, steps: int, seed: int) -> np.ndarray:
    """Beliefs met along random runs of the model (observations drawn from the belief)."""
    rng = np.random.default_rng(seed)
    updater = BeliefUpdater(model)
    beliefs = [model.start]
    b = model.start
    while len(beliefs) < count:
        for _ in range(steps):
            a = int(rng.integers(model.num_actions))
            p = updater.observation_probabilities(b, a)
            b = updater.update(b, a, int(rng.choice(p.size, p=p / p.sum())))
            beliefs.append(b)
        b = model.start
    return np.array(beliefs[:count])


def test_nominal_follows_the_path(robot):
    model, mdp = robot
    nominal = model.states.index("nominal")
    assert model.actions[mdp.policy[nominal]] == "FP"
    for name in NAMES:
        decisor = make_decisor(name, model, mdp=mdp, threshold=0.2 if "-" in name else None)
        assert model.actions[decisor.decide(model.start).action] == "FP", name


def test_split_belief_between_two_problems(robot):
    model, mdp = robot
    rt, nnp = model.state_index("RT"), model.state_index("NNP")
    b = np.zeros(model.num_states)
    b[[rt, nnp]] = 0.5
    mls = make_decisor("MLS", model, mdp=mdp).decide(b)
    assert mls.action == mdp.policy[min(rt, nnp)]  # tie: the lowest state index
    av = make_decisor("AV", model, mdp=mdp).decide(b)
    assert av.action == min(mdp.policy[rt], mdp.policy[nnp])  # tied votes: lowest action
    q = make_decisor("QMDP", model, mdp=mdp).decide(b)
    assert q.action == int(np.argmax(mdp.Q[:, rt] + mdp.Q[:, nnp]))
    for name in ("D-MLS", "A-QMDP"):
        d = make_decisor(name, model, mdp=mdp, threshold=0.05).decide(b)
        expected = d.numbers["expected_entropy"]
        assert model.actions[d.action] == min(expected, key=expected.get)
        assert d.numbers["entropy"] > 0.05


@pytest.mark.parametrize("name", NAMES)
def test_batch_equals_single_on_visited_beliefs(robot, name):
    model, mdp = robot
    beliefs = visited_beliefs(model, 120, 30, seed=3)
    decisor = make_decisor(name, model, mdp=mdp, threshold=0.15 if "-" in name else None)
    single = [decisor.decide(b).action for b in beliefs]
    assert decisor.decide_batch(beliefs).tolist() == single
