"""docs/decisors.md: its example runs and says what the page says; its table names every
strategy."""

import contextlib
import io
import re
from pathlib import Path

from vigia.decision import STRATEGIES

DOC = Path(__file__).resolve().parents[2] / "docs" / "decisors.md"


def test_the_example_runs():
    (code,) = re.findall(r"^```python\n(.*?)^```$", DOC.read_text(), re.S | re.M)
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):
        exec(compile(code, str(DOC), "exec"), {})
    assert re.fullmatch(r"FP - state entropy 0\.\d+ <= K=0\.2: most likely state nominal "
                        r"\(p=0\.\d+\): COMDP policy FP\n", printed.getvalue())


def test_the_table_names_every_strategy():
    names = re.findall(r"^\| `([A-Z-]+)` \|", DOC.read_text(), re.M)
    expanded = {n for n in names if not n.endswith("-X")} | {
        f"{n[0]}-{x}" for n in names if n.endswith("-X") for x in ("MLS", "AV", "QMDP")}
    assert expanded == set(STRATEGIES)
