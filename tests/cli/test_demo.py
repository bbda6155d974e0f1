"""``vigia demo``: the glass panel end to end, decisions printed, figure written."""

from __future__ import annotations

from pathlib import Path

import pytest

from vigia.cli import main


def test_demo_prints_a_new_path_and_writes_the_figure(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["demo", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "-> NP" in out and "ALT" in out
    assert "invisible-obstacle: reached" in out
    assert (tmp_path / "invisible-obstacle-seed0.png").stat().st_size > 10_000
    assert (tmp_path / "invisible-obstacle-seed0.jsonl").is_file()
    # the README shows this output: each decision and the outcome line as printed now
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")
    shown = [line for line in out.splitlines() if " -> " in line or "reached after" in line]
    assert shown and all(line in readme for line in shown), [l for l in shown if l not in readme]
