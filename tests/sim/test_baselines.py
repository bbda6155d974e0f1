"""The belief-blind baselines: always the nominal action, and Nav2-style round-robin."""

from __future__ import annotations

import numpy as np
import pytest

from vigia.errors import UnknownNameError
from vigia.sim.baselines import ConstantAction, RoundRobinRecovery, robot_baselines
from vigia.sim.events import CommonDraws
from vigia.sim.simulator import Simulator, standard_starts


def _actions(model, names: str) -> np.ndarray:
    return np.array([model.action_index(n) for n in names.split()])


def test_constant_action(robot_like_model) -> None:
    fp = ConstantAction(robot_like_model, "FP")
    assert fp.decide(np.array([0.0, 1.0])).action == 0
    assert fp.decide_batch(np.ones((3, 2)) / 2).tolist() == [0, 0, 0]
    with pytest.raises(UnknownNameError, match="did you mean 'FP'"):
        ConstantAction(robot_like_model, "FPP")


def test_round_robin_cycles_recoveries_and_gives_up(robot_like_model) -> None:
    m = robot_like_model
    rr = RoundRobinRecovery(m, nominal="FP", recoveries=("NP", "MA"), give_up="GU",
                            quiet="none", tries=2)
    rr.start_batch(1)
    belief = np.array([[1.0, 0.0]])
    none, eps = m.observation_index("none"), m.observation_index("EPS")
    done = []
    # Symptoms after every FP: FP, NP, FP, MA, FP, GU (2 tries spent), FP, NP, ...
    for _ in range(9):
        a = rr.decide_batch(belief)
        done.append(m.actions[int(a[0])])
        rr.observe_batch(a, np.array([eps if a[0] == 0 else none]))
    assert done == ["FP", "NP", "FP", "MA", "FP", "GU", "FP", "NP", "FP"]
    # A quiet FP step resets the count of tries but not the cycle.
    rr.observe_batch(np.array([0]), np.array([none]))
    assert rr.decide_batch(belief).tolist() == [0]
    rr.observe_batch(np.array([0]), np.array([eps]))
    assert m.actions[int(rr.decide_batch(belief)[0])] == "MA"


def test_round_robin_episodes_are_independent(robot_like_model) -> None:
    m = robot_like_model
    rr = RoundRobinRecovery(m, nominal="FP", recoveries=("NP", "MA"), give_up="GU",
                            quiet="none")
    rr.start_batch(2)
    rr.observe_batch(np.array([0, 0]), np.array([1, 0]))
    assert [m.actions[a] for a in rr.decide_batch(np.ones((2, 2)))] == ["NP", "FP"]
    assert rr.decide(np.array([1.0, 0.0])).reason.startswith("a symptom")


def test_round_robin_beats_never_recovering_on_a_robot_like_model(robot_like_model) -> None:
    (nominal, rr), notes = robot_baselines(robot_like_model)
    assert notes == [] and (nominal.name, rr.name) == ("NOMINAL", "ROUND-ROBIN")
    sim = Simulator(robot_like_model)
    start = standard_starts(robot_like_model)["random"]
    draws = CommonDraws(1, 400)
    assert sim.run(rr, start, draws).mean() > sim.run(nominal, start, draws).mean()


def test_models_without_the_robot_actions_get_no_baselines_and_a_note(tiger_model) -> None:
    found, notes = robot_baselines(tiger_model)
    assert found == [] and "FP" in notes[0] and "left out" in notes[0]
