"""docs/factored.md: the example runs and the trace line it quotes is the one vigia writes."""

from __future__ import annotations

import re
from pathlib import Path

from vigia.belief.factored import FactoredFilter
from vigia.model.generated import generated_model

DOC = Path(__file__).resolve().parents[2] / "docs" / "factored.md"


def test_the_example_runs(capsys):
    block = re.search(r"```python\n(.*?)```", DOC.read_text(), re.S).group(1)  # type: ignore[union-attr]
    exec(compile(block, str(DOC), "exec"), {})
    out = capsys.readouterr().out
    assert out.startswith("factored projected (Boyen-Koller)") and " - most likely state " in out


def test_the_quoted_description_is_current():
    text = " ".join(DOC.read_text().split())
    assert FactoredFilter(generated_model(32)).describe() in text
