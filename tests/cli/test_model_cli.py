"""``vigia model show`` and ``vigia model export``."""

from __future__ import annotations

from vigia.cli import main
from vigia.formats.cassandra import read_pomdp
from vigia.formats.embedded import robot_model
from vigia.model.pomdp import differences


def test_show_prints_structure_and_the_stated_fraction(capsys):
    assert main(["model", "show"]) == 0
    out = capsys.readouterr().out
    assert "128 states x 7 actions x 128 observations, discount 0.85" in out
    assert "state components: NNP HP RT PP WD LST NNA" in out
    assert "observation components: EPS EPM LD SD BO ALT NVP" in out
    assert "    FP  EPS EPM LD SD NVP\n" in out and "    GO  BO\n" in out and "    RL  -\n" in out
    assert "against 229376 in the flat T and O" in out and ", under 3%" in out
    assert "nominal FP" in out and "HP SH" in out


def test_show_of_a_plain_file(tmp_path, capsys):
    path = tmp_path / "tiny.POMDP"
    path.write_text("discount: 0.5\nstates: 2\nactions: 1\nobservations: 1\nT: 0\nidentity\n"
                    "O: 0\nuniform\nR: 0 : * : * : * 1\n")
    assert main(["model", "show", str(path)]) == 0
    out = capsys.readouterr().out
    assert "(plain .POMDP): 2 states x 1 actions x 1 observations" in out
    assert "numbers: 6 in T and O" in out


def test_export_writes_a_plain_pomdp_that_reads_back_identical(tmp_path, capsys):
    out = tmp_path / "robot.POMDP"
    assert main(["model", "export", "-o", str(out)]) == 0
    assert f"wrote {out}: 128 states, 7 actions, 128 observations" in capsys.readouterr().out
    text = out.read_text()
    assert "states: nominal NNP HP NNP_HP RT" in text
    assert "observations: none EPS EPM EPS_EPM LD" in text
    assert differences(robot_model(), read_pomdp(out)) == []


def test_errors_are_messages_with_status_2(tmp_path, capsys):
    bad = tmp_path / "bad.pomdp"
    bad.write_text("actions: a\ncomponents: A\ntransition: A : b : persist\n")
    assert main(["model", "show", str(bad)]) == 2
    assert f"{bad}:3:17: found 'b'" in capsys.readouterr().err
    assert main(["model", "export", "-o", str(tmp_path / "no" / "dir.POMDP")]) == 2
    assert "cannot write" in capsys.readouterr().err


def test_generate_writes_a_factored_file_and_show_refuses_what_does_not_compile(tmp_path, capsys):
    from vigia.formats.factored import read_factored

    out = tmp_path / "g14.pomdp"
    assert main(["model", "generate", "14", "-o", str(out)]) == 0
    assert len(read_factored(out).components) == 14
    assert main(["model", "show", str(out)]) == 2
    err = capsys.readouterr().err
    assert "GiB as dense T and O, over the budget" in err and "Traceback" not in err
