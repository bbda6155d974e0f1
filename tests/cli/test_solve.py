"""``vigia solve``: bounds on the terminal, the policy file, the JSON line, clean errors."""

from __future__ import annotations

import json

from vigia.cli import main
from vigia.formats.alpha import read_alpha
from vigia.formats.cassandra import read_pomdp


def test_solve_writes_the_vectors_and_ends_with_json(corpus_dir, tmp_path, capsys) -> None:
    out = tmp_path / "tiger.alpha"
    model_file = corpus_dir / "tiger.95.pomdp"
    assert main(["solve", str(model_file), "--time-limit", "20", "-o", str(out), "--json"]) == 0
    captured = capsys.readouterr()
    found = json.loads(captured.out.strip().splitlines()[-1])
    assert found["converged"] and found["solver"] == "hsvi"
    assert found["lower"] <= 19.3721 and found["upper"] >= 19.3711
    assert found["seconds"] < 20 and found["alpha_vectors"] == len(read_alpha(out))
    assert read_alpha(out).value(read_pomdp(model_file).start) == found["lower"]
    assert "lower" in captured.err and "upper" in captured.err  # the progress line


def test_solve_prints_a_summary_without_json(corpus_dir, capsys) -> None:
    args = ["solve", str(corpus_dir / "cheese.95.pomdp"), "--solver", "perseus",
            "--time-limit", "1", "--seed", "3"]
    assert main(args) == 0
    line = capsys.readouterr().out.strip()
    assert "perseus" in line and "value of the start belief in [" in line


def test_bad_arguments_exit_2_with_a_message(corpus_dir, tmp_path, capsys) -> None:
    tiger = str(corpus_dir / "tiger.95.pomdp")
    assert main(["solve", tiger, "--time-limit", "0"]) == 2
    assert "--time-limit must be positive" in capsys.readouterr().err
    assert main(["solve", tiger, "--precision", "-1"]) == 2
    assert "--precision must be positive" in capsys.readouterr().err
    bad = tmp_path / "bad.pomdp"
    bad.write_text("discount: 1.0\nvalues: reward\nstates: 1\nactions: 1\nobservations: 1\n"
                   "T: 0 identity\nO: 0 uniform\nR: 0 : * : * : * 1\n")
    assert main(["solve", str(bad), "--time-limit", "1"]) == 2
    assert "discount 1 has no bounded" in capsys.readouterr().err
