"""EM over the factored robot model: the kernel against plain numpy, monotone iterations,
recovery from labels, the fitted file round-trip, and the errors for bad runs."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from vigia.decision import solved_decisor
from vigia.formats.factored import parse_factored
from vigia.formats.numbers import model_numbers
from vigia.learn import LearnError, fit, fitted_text, from_trajectories
from vigia.learn.data import from_records
from vigia.learn.em import dense_tables, expectations, impossible_runs
from vigia.learn.hmm import factor_steps, forward_backward, forward_backward_reference
from vigia.learn.params import named_numbers, perturbed
from vigia.model.robot import robot_factored
from vigia.sim.trajectories import sample_trajectories


@pytest.fixture(scope="module")
def robot():
    return robot_factored()


@pytest.fixture(scope="module")
def simulated(robot):
    flat = robot.compile()
    rng = np.random.default_rng(7)
    return sample_trajectories(flat, solved_decisor("MLS", flat), 20, 60, rng, explore=0.3)


def test_compiled_kernel_equals_plain_numpy_with_labels_and_gaps(robot, simulated):
    runs = from_trajectories(robot, simulated.states, simulated.actions, simulated.observations)
    labels = runs.label_of.copy()
    truth = simulated.states[:, 1:].ravel()
    some = np.random.default_rng(0).random(labels.size) < 0.3
    labels[some] = truth[some]
    observations = runs.observations.copy()
    observations[::7] = -1  # steps without a usable observation
    runs = dataclasses.replace(runs, label_of=labels, observations=observations)
    T, O = dense_tables(robot)
    flat = robot.compile()
    np.testing.assert_array_equal(T, [flat.dense_T(a) for a in range(flat.num_actions)])
    np.testing.assert_array_equal(O, [flat.dense_O(a) for a in range(flat.num_actions)])
    args = (T, O, runs.actions, runs.observations, runs.offsets, runs.starts, runs.label_of,
            runs.masks)
    fast = forward_backward(*args, factors=factor_steps(robot))
    dense = forward_backward(*args)
    plain = forward_backward_reference(*args)
    for other in (dense, plain):
        np.testing.assert_allclose(fast.loglik, other.loglik, rtol=1e-10)
        np.testing.assert_allclose(fast.xi, other.xi, atol=1e-9)
        np.testing.assert_allclose(fast.gz, other.gz, atol=1e-9)
    assert fast.xi.sum() == pytest.approx(runs.steps)
    assert np.all(fast.impossible == -1)


@pytest.mark.parametrize("strength", [0.0, 10.0])
def test_log_likelihood_never_decreases_over_iterations(robot, simulated, strength):
    truth = perturbed(robot, np.random.default_rng(3))
    flat = truth.compile()
    data = sample_trajectories(flat, solved_decisor("MLS", robot.compile()), 15, 60,
                               np.random.default_rng(4), belief_model=robot.compile(),
                               explore=0.3)
    runs = from_trajectories(robot, data.states, data.actions, data.observations)
    result = fit(robot, runs, strength=strength, iterations=8, tolerance=0.0)
    assert len(result.loglik) == 9
    # EM's guarantee: the objective (log-likelihood + log prior) never goes down
    assert np.all(np.diff(result.objective) >= -1e-9 * abs(result.objective[0]))
    if strength == 0.0:
        assert np.all(np.diff(result.loglik) >= -1e-9 * abs(result.loglik[0]))
    assert result.loglik[-1] > result.loglik[0]


def test_labeled_runs_recover_the_true_numbers(robot):
    truth = perturbed(robot, np.random.default_rng(11))
    data = sample_trajectories(truth.compile(), solved_decisor("MLS", robot.compile()), 30, 200,
                               np.random.default_rng(12), belief_model=robot.compile(),
                               explore=0.5)
    runs = from_trajectories(robot, data.states, data.actions, data.observations, labeled=True)
    result = fit(robot, runs, strength=0.0, iterations=3)
    true_numbers = named_numbers(truth)
    assert set(true_numbers) == set(named_numbers(robot))
    checked = 0
    for n in result.numbers:
        if n.trials >= 300:  # well determined: within 4 binomial standard errors
            p = true_numbers[n.name]
            assert abs(n.value - p) <= 4 * np.sqrt(p * (1 - p) / n.trials) + 1e-3, n.name
            checked += 1
    assert checked >= 12


def test_the_fitted_file_reads_back_to_the_fitted_model(robot, simulated):
    runs = from_trajectories(robot, simulated.states, simulated.actions, simulated.observations)
    result = fit(robot, runs, iterations=3)
    text = fitted_text(result, "simulated")
    back = parse_factored(text, "fitted.pomdp")
    T1, O1 = dense_tables(result.model)
    T2, O2 = dense_tables(back)
    np.testing.assert_array_equal(T1, T2)
    np.testing.assert_array_equal(O1, O2)
    first = result.numbers[0]
    assert f"(prior {first.prior:.6g}) from {first.events:.1f} of {first.trials:.1f}" in text
    for n in result.undetermined:
        assert f"#   {n.name}\n" in text and n.value == n.prior
    # each fitted number has the name the file's numbers have (vigia.formats.numbers)
    named = {m.name: m.value for m in model_numbers(text)}
    for n in result.numbers:
        assert named[n.name] == pytest.approx(n.value, rel=1e-12), n.name
    assert result.undetermined and len(result.undetermined) < len(result.numbers)


# -- bad runs --------------------------------------------------------------------------------

def header(robot, **extra):
    return {"kind": "run", "marginals": {c.name: 0.0 for c in robot.components}, **extra}


def step(action="FP", observation="none", **extra):
    return {"kind": "step", "action": action, "observation": observation, **extra}


def test_trace_of_another_model_is_refused_at_its_header(robot):
    records = [{"kind": "run", "marginals": {"A": 0.0, "B": 0.0}}, step()]
    with pytest.raises(LearnError, match=r"t\.jsonl:1: a trace of another model.*--model"):
        from_records(robot, records, "t.jsonl")


def test_missing_fields_and_unknown_names_are_located(robot):
    with pytest.raises(LearnError, match=r"t\.jsonl:2: the step record lacks observation"):
        from_records(robot, [header(robot), {"kind": "step", "action": "FP"}], "t.jsonl")
    with pytest.raises(LearnError, match=r"t\.jsonl:3: action 'NPP' is not an action.*'NP'"):
        from_records(robot, [header(robot), step(), step("NPP")], "t.jsonl")
    with pytest.raises(LearnError, match=r"t\.jsonl:2: observation 'EPX'"):
        from_records(robot, [header(robot), step(observation="EPX")], "t.jsonl")
    with pytest.raises(LearnError, match=r"t\.jsonl:2: the truth names 'HPP'.*'PP'"):
        from_records(robot, [header(robot), step(truth=["HPP"])], "t.jsonl")
    with pytest.raises(LearnError, match=r"t\.jsonl:1: a step before the run header"):
        from_records(robot, [step()], "t.jsonl")


def test_labels_contradicting_the_observations_name_the_step(robot):
    # hardware does not repair itself during FP: HP then nominal is impossible
    records = [header(robot), step(truth=["HP"]), step(observation="EPS", truth=[])]
    runs = from_records(robot, records, "t.jsonl")
    with pytest.raises(LearnError, match=r"t\.jsonl:3: the labels contradict the observations"):
        expectations(robot, runs)
    assert impossible_runs(robot, runs) == [0]
    assert expectations(robot, runs.without_labels([0])).loglik[0] < 0  # observations only
    # ALT is never observed during FP (it is NP's outcome): impossible from every state
    runs = from_records(robot, [header(robot), step(observation="ALT")], "t.jsonl")
    with pytest.raises(LearnError, match=r"t\.jsonl:2: FP observing ALT is impossible"):
        expectations(robot, runs)


def test_vigia_learn_writes_the_fitted_file_and_json(robot, tmp_path, capsys):
    from vigia.cli import main

    lines = [header(robot)] + [step(observation="EPM" if i % 5 == 4 else "none",
                                    truth=["NNP"] if i % 5 == 4 else [])
                               for i in range(40)]
    paths = []
    for k in range(5):
        path = tmp_path / f"run{k}.jsonl"
        path.write_text("\n".join(json.dumps(r) for r in lines) + "\n")
        paths.append(str(path))
    out = tmp_path / "fitted.pomdp"
    assert main(["learn", *paths, "-o", str(out), "--json", "--prior-strength", "5"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["runs"] == 4 and report["held_out"]["runs"] == 1
    assert report["held_out"]["loglik_fitted"] > report["held_out"]["loglik_prior"]
    leak = next(n for n in report["numbers"] if n["name"] == "observation EPM FP leak")
    assert leak["value"] < leak["prior"]  # EPM fired only where NNP was truly active
    assert parse_factored(out.read_text(), str(out)).actions == robot.actions
    assert main(["learn", str(tmp_path / "nothing.jsonl")]) == 2
    assert "no such trace or bag" in capsys.readouterr().err
