"""vigia.extras: a missing optional package is a typed error naming the extra to install."""

import sys

import pytest

from vigia.cli import main
from vigia.errors import VigiaError
from vigia.extras import EXTRAS, MissingExtraError, require


def block(monkeypatch: pytest.MonkeyPatch, package: str, *unload: str) -> None:
    """Make ``package`` unimportable and forget the vigia modules ``unload`` (by prefix)."""
    for name in list(sys.modules):
        if name == package or name.startswith(package + ".") or name.startswith(unload):
            monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, package, None)  # import raises ModuleNotFoundError


@pytest.mark.parametrize(("extra", "module"), [(e, m) for e, ms in EXTRAS.items() for m in ms])
def test_a_missing_module_names_its_extra(monkeypatch, extra, module):
    assert require(extra, module).__name__ == module
    block(monkeypatch, module)
    with pytest.raises(MissingExtraError, match=rf"pip install 'vigia\[{extra}\]'") as error:
        require(extra, module)
    assert isinstance(error.value, VigiaError) and isinstance(error.value, ImportError)
    assert error.value.extra == extra


def test_require_refuses_unknown_extras_and_modules():
    with pytest.raises(VigiaError, match="did you mean 'bench'"):
        require("bnch", "irsim")
    with pytest.raises(VigiaError, match="not a module of the 'plot' extra"):
        require("plot", "irsim")


@pytest.mark.parametrize(("package", "unload", "argv", "extra"), [
    ("irsim", ("vigia.bench",), ["run", "blocked-corridor"], "bench"),
    ("rosbags", ("vigia.ros",), ["replay", "no-such-bag"], "ros"),
])
def test_a_command_whose_extra_is_missing_says_which_to_install(
        monkeypatch, capsys, tmp_path, package, unload, argv, extra):
    block(monkeypatch, package, *unload)
    assert main([*argv, "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert f"pip install 'vigia[{extra}]'" in err and "Traceback" not in err
