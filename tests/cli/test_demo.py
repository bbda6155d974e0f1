"""``vigia demo``: the blocked corridor end to end, decisions printed, figure written."""

from __future__ import annotations

from pathlib import Path

import pytest

from vigia.cli import main


def test_demo_prints_go_then_np_and_writes_the_figure(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert out.index("-> GO") < out.index("-> NP")
    assert "blocked-corridor: reached" in out
    assert (tmp_path / "blocked-corridor-seed0.png").stat().st_size > 10_000
    assert (tmp_path / "blocked-corridor-seed0.jsonl").is_file()
