"""``vigia run``: the list, the JSON object, the trace, the figure, the bag, and bad input."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from vigia.cli import main
from vigia.supervisor import read_trace


def test_list_names_the_scenarios(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "--list"]) == 0
    out = capsys.readouterr().out
    for name in ("nominal", "blocked-corridor", "invisible-obstacle", "degraded-motor"):
        assert f"\n{name} " in f"\n{out}"


def test_json_run_writes_trace_figure_and_bag(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    bag = tmp_path / "run.bag"
    code = main(["run", "nominal", "--json", "--seed", "1", "--out", str(tmp_path),
                 "--bag", str(bag)])
    assert code == 0
    result = json.loads(capsys.readouterr().out)
    assert result["reached_goal"] is True and set(result["actions"]) == {"FP"}
    assert 40 < result["duration"] < 100
    records = read_trace(result["trace"])
    steps = [r for r in records if r["kind"] == "step"]
    assert [r["action"] for r in steps] == result["actions"]
    assert records[0]["kind"] == "run" and records[-1]["kind"] == "end"
    assert Path(result["figure"]).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert any(bag.glob("*.mcap"))


def test_unknown_scenario_is_a_clear_error(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "nomnal"]) == 2
    assert "did you mean 'nominal'" in capsys.readouterr().err
    assert main(["run"]) == 2
    assert "vigia run --list" in capsys.readouterr().err
    assert main(["run", "nominal", "--decisor", "MLZ", "--out", str(tmp_path)]) == 2
    assert "unknown strategy 'MLZ'" in capsys.readouterr().err
    assert main(["run", "nominal", "--navigator", "nav3", "--out", str(tmp_path)]) == 2
    assert "unknown navigator 'nav3' (did you mean 'nav2'?)" in capsys.readouterr().err
    assert main(["run", "nominal", "--navigator", "nav2", "--decisor", "MLS", "--out",
                 str(tmp_path)]) == 2
    assert "has its own" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())  # refused before any file was written


def test_json_names_the_navigator(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "local-minimum", "--navigator", "nav2+", "--json", "--out",
                 str(tmp_path)]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["navigator"] == "nav2+" and result["reached_goal"] is True


def test_a_model_past_the_flat_path_runs_on_factored_beliefs(tmp_path: Path,
                                                            capsys: pytest.CaptureFixture[str]
                                                            ) -> None:
    model = tmp_path / "g18.pomdp"
    assert main(["model", "generate", "18", "-o", str(model)]) == 0
    assert main(["run", "nominal", "--json", "--model", str(model), "--decisor", "MLS",
                 "--out", str(tmp_path)]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["reached_goal"] is True and set(result["actions"]) == {"FP"}
    header = read_trace(result["trace"])[0]
    assert header["belief"].startswith("factored projected") and header["decisor"] == "MLS"


def test_a_scenario_file_in_the_new_language_runs(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "maps").mkdir()
    (tmp_path / "maps" / "strip.map").write_text(
        "#########\n#.......#\n#.a...b.#\n#.......#\n#########\n")
    path = tmp_path / "mine.toml"
    path.write_text('split = "evaluation"\nfloor = "maps/strip.map"\ncell = 1.0\nstart = "a"\n'
                    'goals = ["b"]\ntime_limit = 30\n[[obstacles]]\nname = "cart"\n'
                    'box = [7.0, 1.2, 7.4, 1.6]\n[[faults]]\nkind = "move"\nobstacle = "cart"\n'
                    'after_task = 1\nby = [0.0, 1.0]\n[expect]\nno_recovery = true\n')
    assert main(["run", str(path), "--json", "--out", str(tmp_path)]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["reached_goal"] is True and result["recoveries"] == []
    assert main(["run", "--list"]) == 0
    assert "\nhospital-bed-then-motor        evaluation " in capsys.readouterr().out
