"""``vigia check``: a line (or a JSON object) per file; bad files on stderr with exit status 2."""

from __future__ import annotations

import json

from vigia.cli import check, main
from vigia.formats.cassandra import read_pomdp
from vigia.model import POMDP

TIGER = """discount: 0.95
values: reward
states: tiger-left tiger-right
actions: listen open-left open-right
observations: tiger-left tiger-right
start: uniform
T: listen identity
T: open-left uniform
T: open-right uniform
O: listen
0.85 0.15
0.15 0.85
O: open-left uniform
O: open-right uniform
R: listen : * : * : * -1
R: open-left : tiger-left : * : * -100
R: open-left : tiger-right : * : * 10
R: open-right : tiger-left : * : * 10
R: open-right : tiger-right : * : * -100
"""


def test_check_reports_each_file_and_goes_on_after_a_bad_one(tmp_path, capsys):
    good, bad = tmp_path / "tiger.pomdp", tmp_path / "bad.pomdp"
    good.write_text(TIGER)
    bad.write_text(TIGER.replace("0.85 0.15", "0.85 .15"))
    assert main(["check", str(bad), str(good)]) == 2
    out, err = capsys.readouterr()
    assert f"{bad}:11:6: found '.15'" in err and "write a leading zero" in err
    assert out.startswith(f"{good}: 2 states, 3 actions, 2 observations, discount 0.95, dense, ")
    assert "5 reward entries, consistent" in out


def test_check_json_has_the_stable_keys(tmp_path, capsys):
    good = tmp_path / "tiger.pomdp"
    good.write_text(TIGER)
    assert main(["check", "--json", str(good), str(good)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 2
    report = json.loads(lines[0])
    assert {k: report[k] for k in ("file", "states", "actions", "observations", "discount",
                                   "storage", "consistent", "reward_entries")} == {
        "file": str(good), "states": 2, "actions": 3, "observations": 2, "discount": 0.95,
        "storage": "dense", "consistent": True, "reward_entries": 5}
    assert report["T_density"] == 10 / 12 and report["O_density"] == 1.0
    assert report["problems"] == [] and report["seconds"] >= 0


def test_check_corpus_file(corpus_dir, capsys):
    assert main(["check", "--json", str(corpus_dir / "tag-avoid.pomdp")]) == 0
    report = json.loads(capsys.readouterr().out)
    assert (report["states"], report["actions"], report["observations"]) == (870, 5, 30)


def test_check_missing_file(tmp_path, capsys):
    assert main(["check", str(tmp_path / "missing.pomdp")]) == 2
    assert "missing.pomdp" in capsys.readouterr().err


def test_check_reports_an_inconsistent_model(tmp_path, capsys, monkeypatch):
    good = tmp_path / "tiger.pomdp"
    good.write_text(TIGER)
    model = read_pomdp(good)
    unsound = POMDP(model.states, model.actions, model.observations, 1.5, model.start, model.T,
                    model.O, model.rewards, model.source)
    monkeypatch.setattr(check, "load_model", lambda name: unsound)  # e.g. a factored file
    assert main(["check", "--json", str(good)]) == 2
    out, err = capsys.readouterr()
    assert json.loads(out)["problems"] == ["discount 1.5 is outside [0, 1]"]
    assert "inconsistent model:\n  discount 1.5 is outside [0, 1]" in err
