"""docs/bench.md: every scenario example loads and means what the page says; the scenario table
names every embedded scenario with its split."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

from vigia.bench.scenario import load_scenario, scenario_names, scenario_path
from vigia.errors import ConfigError

DOC = Path(__file__).resolve().parents[2] / "docs" / "bench.md"
BLOCK = re.compile(r"^```([^\n]*)\n(.*?)^```$", re.S | re.M)


def _blocks(kind: str) -> list[str]:
    return [body for info, body in BLOCK.findall(DOC.read_text()) if info.strip() == kind]


def _beside_the_floors(tmp_path: Path, text: str) -> str:
    folder = scenario_path("nominal").parent
    for floor in ("office.map", "hospital.map"):
        shutil.copy(folder / floor, tmp_path / floor)
    path = tmp_path / "example.toml"
    path.write_text(text)
    return str(path)


def test_the_examples_load(tmp_path: Path) -> None:
    examples = _blocks("toml scenario")
    assert len(examples) >= 3
    loaded = [load_scenario(_beside_the_floors(tmp_path, text)) for text in examples]
    two, coming_and_going, kidnap = loaded[:3]
    assert two.split == "evaluation" and two.floor.cell == 0.3
    assert [f.kind for f in two.faults] == ["motor"] and two.faults[0].trigger.near == (20.0, 10.2)
    assert two.expect.first == "SH"
    assert two.obstacles == load_scenario("hospital-bed-then-motor").obstacles
    kinds = [(f.kind, f.obstacle) for f in coming_and_going.faults]
    assert kinds == [("appear", "person"), ("disappear", "person"), ("move", "trolley")]
    assert coming_and_going.absent_at_start == {"person"}
    assert coming_and_going.faults[2].trigger.after_task == 1
    assert coming_and_going.expect.tasks == ("reached", "reached")
    assert kidnap.split == "tuning" and kidnap.faults[0].to == (8.0, 9.0)
    assert kidnap.faults[1].trigger.after_recovery == "any"
    assert (kidnap.faults[1].dx, kidnap.faults[1].dy, kidnap.faults[1].heading) == (0.8, -0.4, 15)


def test_the_error_example_says_what_the_reader_says(tmp_path: Path) -> None:
    (bad,), (said,) = _blocks("toml error"), _blocks("text")[-1:]
    path = _beside_the_floors(tmp_path, bad)
    with pytest.raises(ConfigError) as error:
        load_scenario(path)
    assert str(error.value) == said.strip().replace("FILE", path)


def test_the_scenario_table_names_every_scenario_with_its_split() -> None:
    rows = re.findall(r"^\| ((?:`[a-z0-9-]+`(?:, )?)+) \| (tuning|evaluation) \|", DOC.read_text(),
                      re.M)
    listed = {name: split for names, split in rows for name in re.findall(r"`([^`]+)`", names)}
    assert listed == {name: load_scenario(name).split for name in scenario_names()}


def test_the_results_table_is_the_one_its_runs_give() -> None:
    """The table between the bench markers is what ``bench_nav.py --merge`` writes from the runs
    kept beside the page (docs/data/bench-nav.jsonl): no number in it was edited by hand."""
    from vigia.bench.report import is_nominal, read_outcomes, table

    runs = read_outcomes(DOC.parent / "data" / "bench-nav.jsonl")
    scenarios = {o.scenario: load_scenario(o.scenario) for o in runs}
    text = table(runs, {n: s.split for n, s in scenarios.items()},
                 {n: is_nominal(s) for n, s in scenarios.items()})
    shown = DOC.read_text().split("<!-- bench:begin -->\n")[1].split("<!-- bench:end -->")[0]
    assert shown.startswith(text + "\n\nSeeds per scenario and navigator: 3, 5, 30; 3480 runs")
    assert len({o.seed for o in runs if o.navigator == "nav2" and o.scenario == "nominal"}) == 30
