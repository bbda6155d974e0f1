"""``vigia convert IN -o OUT``: a normalized .POMDP that reads back as the same model."""

from __future__ import annotations

from vigia.cli import main
from vigia.formats.cassandra import read_pomdp
from vigia.model.pomdp import differences


def test_convert_keeps_the_model(corpus_dir, tmp_path, capsys):
    source, out = corpus_dir / "bridge-repair.pomdp", tmp_path / "out.pomdp"
    assert main(["convert", str(source), "-o", str(out)]) == 0
    assert f"wrote {out}: 5 states, 12 actions, 5 observations" in capsys.readouterr().out
    text = out.read_text()
    assert "values: reward\n" in text  # the file's costs, written as negated rewards
    assert differences(read_pomdp(source), read_pomdp(out)) == []


def test_convert_bad_input_is_an_error_not_a_traceback(tmp_path, capsys):
    bad = tmp_path / "bad.pomdp"
    bad.write_text("discount: 0.9\nstates: 2\nactions: 1\nobservations: 1\nT: 0 : 0 : 5 1\n")
    assert main(["convert", str(bad), "-o", str(tmp_path / "out.pomdp")]) == 2
    err = capsys.readouterr().err
    assert f"{bad}:5:12: found '5', expected a state index from 0 to 1" in err
    assert not (tmp_path / "out.pomdp").exists()
