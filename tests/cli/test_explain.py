"""``vigia explain``: the shipped scripts give the paper's actions; scripts' errors are clear."""

from __future__ import annotations

import json

import pytest

from vigia.cli import main
from vigia.explain import load_script, shipped_scripts
from vigia.formats.embedded import robot_model

PAPER = {
    "blocked-corridor": "FP FP FP GO NP FP FP FP",
    "invisible-obstacle": "FP FP FP FP MA FP FP NP FP FP",
}


def test_the_shipped_scripts_are_the_papers():
    assert shipped_scripts() == tuple(sorted(PAPER))


@pytest.mark.parametrize("script", sorted(PAPER))
def test_explain_prints_the_step_table_and_the_papers_actions(script, capsys):
    assert main(["explain", script]) == 0
    out = capsys.readouterr().out
    assert f"actions: {PAPER[script]}\nas the script expects" in out
    assert "most likely states" in out and "  NNP  " in out
    assert "why: most likely state nominal (p=1): COMDP policy FP" in out


@pytest.mark.parametrize("script", sorted(PAPER))
def test_explain_json_is_one_object_per_step(script, capsys):
    assert main(["explain", script, "--json"]) == 0
    steps = json.loads(capsys.readouterr().out)
    assert " ".join(s["action"] for s in steps) == PAPER[script]
    model = robot_model()
    for s in steps:
        assert s["observation"] in model.observations
        assert set(s["marginals"]) == {"NNP", "HP", "RT", "PP", "WD", "LST", "NNA"}
        assert 0.0 <= s["marginals"]["RT"] <= 1.0 and s["reason"]
    assert steps[3 if script == "blocked-corridor" else 4]["observation"] == "none"


def test_another_decisor_runs_without_the_mls_expectation(capsys):
    assert main(["explain", "invisible-obstacle", "--decisor", "QMDP", "--json"]) == 0
    assert all(s["reason"] for s in json.loads(capsys.readouterr().out))


SCRIPT = """
steps = 3
expect = ["FP", "FP", "GO"]
[phases.one]
FP = "EPM"
GO = "none"
"""


def test_a_user_script_that_the_run_does_not_reproduce_exits_1(tmp_path, capsys):
    path = tmp_path / "mine.toml"
    path.write_text(SCRIPT)
    assert main(["explain", str(path)]) == 1
    out = capsys.readouterr().out
    assert "actions: FP FP FP" in out
    assert "the script expects FP FP GO under MLS: the run differs" in out
    assert load_script(path).name == "mine"


@pytest.mark.parametrize(("text", "message"), [
    ("steps = [", "not valid TOML"),
    ("steps = 0\n[phases.a]\nFP = 'none'", "'steps' must be a positive integer"),
    ("steps = 1\nexpect = 'FP'\n[phases.a]\nFP = 'none'", "'expect' must be a list"),
    ("steps = 1\ndecisor = 3\n[phases.a]\nFP = 'none'", "'decisor' must be a strategy"),
    ("steps = 1\nsteps_ = 1\n[phases.a]\nFP = 'none'", "unknown key 'steps_'"),
    ("steps = 1", "needs [phases.NAME] tables"),
    ("steps = 1\nphases = { a = 1 }", "phases.a must be a table"),
    ("steps = 1\n[phases.a]\nFP = 3", "phases.a.FP: expected an observation name"),
    ("steps = 1\n[phases.a]\nFP = { observe = 'EPM', then = 'b' }", "phase 'b', which"),
    ("steps = 1\n[phases.a]\nFP = 'EPX'", "unknown observation 'EPX' (did you mean 'EPS'?)"),
    ("steps = 1\n[phases.a]\nFP = 'ALT'", "phases.a.FP: FP can never observe ALT"),
    ("steps = 1\n[phases.a]\nFPP = 'none'", "unknown action 'FPP' (did you mean 'FP'"),
    ("steps = 1\nexpect = ['GX']\n[phases.a]\nFP = 'none'", "expect: unknown action 'GX'"),
    ("steps = 1\n[phases.a]\nGO = 'none'", "the decisor chose FP"),
    ("steps = 1\ndecisor = 'MLX'\n[phases.a]\nFP = 'none'", "unknown strategy 'MLX'"),
])
def test_script_errors_are_messages_with_status_2(tmp_path, capsys, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    assert main(["explain", str(path)]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_an_unknown_script_name_says_which_ship(capsys):
    assert main(["explain", "blocked-coridor"]) == 2
    assert "did you mean 'blocked-corridor'" in capsys.readouterr().err


def test_an_observation_the_belief_rules_out_is_a_message(tmp_path, capsys):
    model, script = tmp_path / "m.pomdp", tmp_path / "s.toml"
    model.write_text("discount: 0.9\nstates: nominal X\nactions: go\nobservations: none X\n"
                     "start: 1 0\nT: go identity\nO: go\n1 0\n0 1\nR: go : * : * : * 1\n")
    script.write_text('steps = 1\n[phases.a]\ngo = "X"\n')  # go can see X, but not from nominal
    assert main(["explain", str(script), "--model", str(model)]) == 2
    err = capsys.readouterr().err
    assert "s.toml: step 1, phase a: " in err and "'X' has probability 0" in err
