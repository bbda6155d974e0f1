"""``vigia evaluate``: the table, the JSON object, the figure, and bad arguments."""

from __future__ import annotations

import json

import numpy as np
import pytest

from vigia.cli import main
from vigia.formats import load_model
from vigia.formats.alpha import write_alpha
from vigia.solvers.pointbased import solve

FAST = ["--episodes", "60", "--sweep-episodes", "20", "--quiet"]


def test_json_on_a_corpus_file_with_every_strategy(corpus_dir, tmp_path, capsys) -> None:
    rc = main(["evaluate", str(corpus_dir / "tiger.95.pomdp"), *FAST, "--policy-seconds", "1",
               "--horizon", "40", "--seed", "4", "--json", "-o", str(tmp_path)])
    assert rc == 0
    found = json.loads(capsys.readouterr().out)
    rows = found["results"]
    names = ["OMNI", "MLS", "AV", "QMDP", "D-MLS", "D-AV", "D-QMDP", "A-MLS", "A-AV", "A-QMDP",
             "POLICY"]
    assert [(r["strategy"], r["start"]) for r in rows] == [
        (n, s) for s in ("nominal", "random") for n in names]
    for r in rows:
        assert {"strategy", "start", "mean", "ci95", "episodes", "K"} <= set(r)
        assert r["episodes"] == 60
        assert (r["K"] is not None) == (r["strategy"][:2] in ("D-", "A-"))
    assert found["seed"] == 4 and found["policy"]["time_limit"] == 1.0
    assert any("left out" in note for note in found["notes"])
    assert (tmp_path / "figure3.png").stat().st_size > 10_000
    assert found["figure"] == str(tmp_path / "figure3.png")


def test_table_on_the_robot_with_its_baselines(tmp_path, capsys) -> None:
    rc = main(["evaluate", "--episodes", "60", "--strategies", "OMNI,MLS,NOMINAL,ROUND-ROBIN",
               "-o", str(tmp_path)])
    assert rc == 0
    out, err = capsys.readouterr()
    lines = out.splitlines()
    assert "discount 0.85" in lines[0] and "seed 0" in lines[0]
    for name in ("OMNI", "MLS", "NOMINAL", "ROUND-ROBIN"):
        assert any(line.startswith(name + " ") for line in lines)
    assert "figure3.png" in err
    assert "evaluate:" in err and "step/s" in err  # the progress bar, on stderr


def test_a_given_policy_is_used_instead_of_solving(corpus_dir, tmp_path, capsys) -> None:
    tiger = corpus_dir / "tiger.95.pomdp"
    found = solve(load_model(tiger), time_limit=0.5, rng=np.random.default_rng(0))
    write_alpha(found.alpha, tmp_path / "tiger.alpha")
    args = ["evaluate", str(tiger), *FAST, "--horizon", "30", "--strategies", "POLICY",
            "--policy", str(tmp_path / "tiger.alpha"), "-o", str(tmp_path)]
    assert main([*args, "--json"]) == 0
    given = json.loads(capsys.readouterr().out)
    assert given["policy"] == {} and given["results"][0]["strategy"] == "POLICY"
    assert main(args) == 0
    assert f"the alpha vectors of {tmp_path / 'tiger.alpha'}" in capsys.readouterr().out


def test_a_policy_of_another_model_is_refused(corpus_dir, tmp_path, capsys) -> None:
    tiger = load_model(corpus_dir / "tiger.95.pomdp")
    write_alpha(solve(tiger, time_limit=0.5, rng=np.random.default_rng(0)).alpha,
                tmp_path / "tiger.alpha")
    assert main(["evaluate", "--policy", str(tmp_path / "tiger.alpha"), "--strategies", "POLICY",
                 *FAST, "-o", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("vigia evaluate: error:") and "128 states" in err


@pytest.mark.parametrize(("args", "message"), [
    (["--policy", "no/such.alpha"], "cannot read the policy"),
    (["no/such/model.pomdp"], "cannot read the model"),
    (["--strategies", "MSL"], "did you mean 'MLS'"),
    (["--starts", "nominal,randon"], "did you mean 'random'"),
    (["--episodes", "0"], "episodes must be at least 1"),
    (["--tolerance", "-1"], "tolerance must be positive"),
])
def test_bad_arguments_exit_2_with_a_message(args, message, tmp_path, capsys) -> None:
    assert main(["evaluate", *args, "--quiet", "-o", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("vigia evaluate: error:") and message in err
    assert "Traceback" not in err


def test_the_model_start_can_be_chosen(corpus_dir, tmp_path, capsys) -> None:
    args = ["evaluate", str(corpus_dir / "tiger.95.pomdp"), *FAST, "--horizon", "30",
            "--strategies", "QMDP", "--starts", "model", "--json", "-o", str(tmp_path)]
    assert main(args) == 0
    rows = json.loads(capsys.readouterr().out)["results"]
    assert [(r["strategy"], r["start"]) for r in rows] == [("QMDP", "model")]
