"""The embedded robot model: sizes, names, consistency, and the paper's behaviour under MLS."""

from __future__ import annotations

import numpy as np
import pytest

from vigia.belief import BeliefUpdater
from vigia.decision import solved_decisor
from vigia.explain import load_script, replay
from vigia.formats import load_model
from vigia.formats.cassandra import read_pomdp, write_pomdp
from vigia.formats.embedded import robot_factored, robot_model
from vigia.formats.lexer import tokenize
from vigia.model.joint import observation_components
from vigia.model.pomdp import consistency_problems, differences
from vigia.model.robot import robot_text
from vigia.solvers.mdp import value_iteration

TABLE1 = ("NNP", "HP", "RT", "PP", "WD", "LST", "NNA")
TABLE3 = ("EPS", "EPM", "LD", "SD", "BO", "ALT", "NVP")  # NVP: Table 3's NNA row


def test_robot_model_is_128_by_7_by_128_and_consistent():
    model = robot_model()
    assert (model.num_states, model.num_actions, model.num_observations) == (128, 7, 128)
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


def test_the_factored_file_states_under_3_percent_of_the_flat_numbers():
    factored = robot_factored()
    assert factored.flat_numbers() == 128 * 7 * 128 + 128 * 7 * 128
    assert factored.stated_numbers() < 0.03 * factored.flat_numbers()


def test_every_number_in_the_embedded_file_is_commented():
    for number, line in enumerate(robot_text().splitlines(), 1):
        code, _, comment = line.partition("#")
        if any(t.is_number for t in tokenize(code)):
            assert comment.strip(), f"robot.pomdp:{number} states a number without its reason"


def test_observability_is_table_4():
    model = robot_model()
    observed = {
        action: {c for z in np.flatnonzero(model.dense_O(a).sum(axis=0) > 0)
                 for c in observation_components(model, z)}
        for a, action in enumerate(model.actions)
    }
    assert observed == {"FP": {"EPS", "EPM", "LD", "SD", "NVP"}, "NP": {"ALT"}, "RL": set(),
                        "GO": {"BO"}, "MA": set(), "SH": set(), "GU": set()}


def test_the_comdp_policy_is_sane():
    model = robot_model()
    policy = value_iteration(model).policy
    act = {s: model.actions[policy[model.state_index(s)]] for s in
           ("nominal", "HP", "NNP", "RT", "RT_PP", "NNP_PP", "LST", "NNA", "HP_NNA", "NNP_NNA")}
    assert act == {"nominal": "FP", "HP": "SH", "NNP": "NP", "RT": "GO", "RT_PP": "MA",
                   "NNP_PP": "NP", "LST": "RL", "NNA": "FP", "HP_NNA": "SH",
                   "NNP_NNA": "GU"}  # blocked with no way round: the task cannot be done


def test_mls_follows_the_path_while_nothing_fires():
    model = robot_model()
    mls = solved_decisor("MLS", model)
    updater = BeliefUpdater(model)
    belief = model.start
    for _ in range(20):
        decision = mls.decide(belief)
        assert model.actions[decision.action] == "FP"
        belief = updater.update(belief, decision.action, model.observation_index("none"))
    assert belief[0] > 0.95


def test_give_up_starts_the_next_task():
    model = robot_model()
    gu = model.dense_T(model.action_index("GU"))
    blocked = model.state_index("NNP_NNA")
    assert gu[blocked, model.state_index("nominal")] == pytest.approx(0.99 * 0.95)
    hardware = model.state_index("HP")
    assert gu[hardware, hardware] == pytest.approx(0.99 * 0.95)  # the robot's own problem stays


@pytest.mark.parametrize("script", ["blocked-corridor", "invisible-obstacle"])
def test_the_scripted_runs_of_section_6_1_give_the_papers_actions(script):
    model = robot_model()
    loaded = load_script(script)
    steps = replay(loaded, model, solved_decisor("MLS", model))
    actions = [s.action for s in steps]
    assert tuple(actions) == loaded.expect
    recoveries = [a for a in actions if a != "FP"]
    assert recoveries == (["GO", "NP"] if script == "blocked-corridor" else ["MA", "NP"])


def test_invisible_obstacle_beliefs_move_as_the_paper_tells():
    model = robot_model()
    steps = replay(load_script("invisible-obstacle"), model, solved_decisor("MLS", model))
    ma = next(i for i, s in enumerate(steps) if s.action == "MA")
    np_ = next(i for i, s in enumerate(steps) if s.action == "NP")
    nnp, rt_pp = model.state_index("NNP"), model.state_index("RT_PP")
    assert steps[ma - 1].top_states[0][0] == "RT_PP"  # PP/RT rose ...
    assert steps.beliefs[ma - 1][rt_pp] > steps.beliefs[1][rt_pp]
    assert steps.beliefs[ma - 1][nnp] < steps.beliefs[1][nnp]  # ... while NNP fell
    assert steps[ma].marginals["RT"] < 0.5 * steps[ma - 1].marginals["RT"]  # MA cleared RT
    assert steps[np_ - 1].top_states[0][0] == "NNP_PP"


def test_export_reads_back_identical(tmp_path):
    model = robot_model()
    path = tmp_path / "robot.POMDP"
    write_pomdp(model, path)
    back = read_pomdp(path)
    assert differences(model, back) == []
    np.testing.assert_array_equal(back.R, model.R)


def test_load_model_routes_the_embedded_file_by_content(tmp_path):
    path = tmp_path / "my_robot.POMDP"  # a factored file, whatever its name says
    path.write_text(robot_text())
    model = load_model(path)
    assert model.source == str(path)
    assert model.states == robot_model().states
    assert load_model("robot") is robot_model() and load_model() is robot_model()


def test_the_fitted_robot_model_keeps_the_papers_structure_with_other_numbers():
    """``robot-fitted`` (the bench robot's tuning runs, fitted by vigia learn) changes numbers,
    never the structure: the same components, actions, rules and rewards."""
    hand, fitted = robot_factored(), robot_factored("robot-fitted")
    assert fitted.source == "robot-fitted.pomdp"
    assert (fitted.components, fitted.observation_components, fitted.actions, fitted.observable,
            fitted.discount, fitted.rewards) == (hand.components, hand.observation_components,
                                                 hand.actions, hand.observable, hand.discount,
                                                 hand.rewards)
    shape = [(r.component, r.actions, r.given, np.shape(r.table)) for r in hand.transitions]
    assert [(r.component, r.actions, r.given, np.shape(r.table))
            for r in fitted.transitions] == shape
    assert [(r.component, r.actions, r.given) for r in fitted.observations] == [
        (r.component, r.actions, r.given) for r in hand.observations]
    changed = [r.component for r, h in zip(fitted.transitions, hand.transitions, strict=True)
               if not np.allclose(r.table, h.table)]
    assert {"NNP", "LST", "NNA"} <= set(changed)
    model = load_model("robot-fitted")
    assert (model.num_states, model.num_actions, model.num_observations) == (128, 7, 128)
    assert consistency_problems(model) == []
    assert "fitted by vigia learn" in robot_text("robot-fitted.pomdp").splitlines()[1]


def test_an_unknown_embedded_model_is_refused_by_name():
    from vigia.errors import UnknownNameError

    with pytest.raises(UnknownNameError, match="unknown embedded model 'robot-fited' "
                       "\\(did you mean 'robot-fitted'\\?\\)"):
        robot_factored("robot-fited")
