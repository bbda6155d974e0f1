"""Sweep files, their settings, the table and the tornado, on the fast ``scripts`` target."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from vigia.cli import main
from vigia.errors import ConfigError, ParseError, UnknownNameError
from vigia.sweep import parse_spec, read_spec, sweep

SCRIPTS = {"target": "scripts", "mode": "one-at-a-time",
           "params": {"transition NNP FP arise": {"scale": [0.5, 2.0]},
                      "observation EPM FP leak": {"scale": [0.5, 2.0]}}}


def test_one_at_a_time_runs_the_model_then_each_number_at_each_end() -> None:
    spec = parse_spec(SCRIPTS)
    labels = [s.label for s in spec.settings()]
    assert labels == ["as it is", "transition NNP FP arise = 0.0075",
                      "transition NNP FP arise = 0.03", "observation EPM FP leak = 0.04",
                      "observation EPM FP leak = 0.16"]


def test_the_model_as_it_is_keeps_both_scripted_runs_and_the_tornado_ranks_by_spread() -> None:
    found = sweep(parse_spec({**SCRIPTS, "metric": "invisible-obstacle kept"}))
    base = found.means()[0]
    assert isinstance(base, dict) and all(v == 1.0 for v in base.values())
    bars = found.tornado()
    assert [b.spread for b in bars] == sorted((b.spread for b in bars), reverse=True)
    assert {b.name for b in bars} == set(SCRIPTS["params"])


def test_a_grid_runs_every_combination_and_a_random_sweep_repeats_from_its_seed() -> None:
    grid = parse_spec({"target": "scripts", "mode": "grid",
                       "params": {"transition NNP FP arise": {"values": [0.01, 0.02, 0.03]},
                                  "observation EPM FP leak": {"values": [0.05, 0.1]}}})
    assert len(grid.settings()) == 6
    spec = {"target": "scripts", "mode": "random", "random": {"samples": 4, "seed": 3},
            "params": {"transition NNP FP arise": {"scale": [0.5, 2.0]}}}
    a, b = parse_spec(spec).settings(), parse_spec(spec).settings()
    assert a == b and len({s.values for s in a}) == 4
    assert all(0.0075 <= s.values[0][1] <= 0.03 for s in a)


def test_a_setting_that_makes_no_model_is_reported_not_raised() -> None:
    found = sweep(parse_spec({"target": "scripts", "mode": "grid",
                              "params": {"transition NNP GU to 1": {"values": [0.99, 0.5]}}}))
    means = found.means()
    assert isinstance(means[0], dict)
    assert isinstance(means[1], str) and "robot" in means[1]
    assert "invalid:" in found.table()


@pytest.mark.parametrize(("table", "message"), [
    ({"targt": "scripts"}, "did you mean 'target'"),
    ({"target": "bech"}, "did you mean 'bench'"),
    ({"params": {}}, "names no number"),
    ({"params": {"transition NNP FP arize": {"scale": [0.5, 2]}}}, "did you mean"),
    ({"params": {"transition NNP FP arise": {"scale": [0.5]}}}, "two values"),
    ({"params": {"transition NNP FP arise": {"values": [0.1, float("nan")]}}}, "finite"),
    ({"mode": "grid", "params": {"*": {"scale": [0.5, 2]}}}, "one at a time"),
    ({"params": {"nothing *": {"scale": [0.5, 2]}}}, "matches no"),
    ({"params": {"monitors.EPS.radius": {"values": [0.2, 0.5]}}}, "only on the bench"),
    ({"target": "bench", "params": {"transition NNP FP arise": {"scale": [0.5, 2]}}},
     "needs \\[bench\\] scenarios"),
    ({"seeds": [], "params": {"transition NNP FP arise": {"scale": [0.5, 2]}}}, "non-empty"),
])
def test_bad_sweep_files_are_config_errors(table: dict, message: str) -> None:
    with pytest.raises((ConfigError, UnknownNameError), match=message):
        parse_spec(table)


def test_a_bad_file_names_itself(tmp_path: Path) -> None:
    path = tmp_path / "bad.toml"
    path.write_text("target = \n")
    with pytest.raises(ConfigError, match=r"bad\.toml:1:10: not valid TOML"):
        read_spec(path)
    path.write_bytes(b"\xff")
    with pytest.raises(ParseError, match=r"bad\.toml:1:1: found the byte 0xff"):
        read_spec(path)


def test_the_command_prints_json_with_the_tornado(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    spec = tmp_path / "s.toml"
    spec.write_text('target = "scripts"\nmode = "one-at-a-time"\n[params]\n'
                    '"observation EPM FP leak" = { scale = [0.5, 2.0] }\n')
    assert main(["sweep", str(spec), "--json", "--quiet", "-o", str(tmp_path)]) == 0
    found = json.loads(capsys.readouterr().out)
    assert found["settings"][0]["label"] == "as it is"
    assert [b["name"] for b in found["tornado"]] == ["observation EPM FP leak"]
    assert Path(found["figure"]).is_file()


def test_the_command_lists_the_numbers_and_refuses_an_unknown_sweep(
        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sweep", "--numbers"]) == 0
    assert "transition NNP FP arise" in capsys.readouterr().out
    assert main(["sweep", "tornadoo"]) == 2
    assert "did you mean 'tornado'" in capsys.readouterr().err


def test_the_shipped_sweeps_read() -> None:
    from vigia.cli.sweep import shipped_sweeps, sweep_path

    assert {"sensitivity", "tornado", "monitors"} <= set(shipped_sweeps())
    for name in shipped_sweeps():
        assert read_spec(sweep_path(name)).settings()
