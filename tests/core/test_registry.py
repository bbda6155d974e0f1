"""Registries by name: vigia's own entries, plugins through real entry points, did-you-mean."""

from __future__ import annotations

import sys
import textwrap

import pytest

from vigia.core.registry import Registry
from vigia.decision import DECISORS, make_decisor
from vigia.errors import ConfigError, UnknownNameError
from vigia.formats.embedded import robot_model
from vigia.monitors import MONITOR_KINDS, build_monitors
from vigia.solvers import SOLVERS, solve
from vigia.testing import check_monitor


@pytest.fixture
def plugin(tmp_path, monkeypatch):
    """``install(entry_points_txt, module_source)``: an installed distribution on sys.path, as
    pip would leave it (a module and its .dist-info with entry_points.txt)."""
    def install(entry_points: str, source: str, name: str = "vigia_plugin_demo") -> None:
        (tmp_path / f"{name}.py").write_text(textwrap.dedent(source))
        info = tmp_path / f"{name}-1.0.dist-info"
        info.mkdir()
        (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 1.0\n")
        (info / "entry_points.txt").write_text(textwrap.dedent(entry_points))
        monkeypatch.syspath_prepend(str(tmp_path))
        for registry in (MONITOR_KINDS, DECISORS, SOLVERS):
            registry.refresh()

    yield install
    sys.modules.pop("vigia_plugin_demo", None)
    monkeypatch.undo()
    for registry in (MONITOR_KINDS, DECISORS, SOLVERS):
        registry.refresh()


MONITOR = """
    from dataclasses import dataclass
    from vigia.monitors import Monitor
    from vigia.monitors.base import parameter

    @dataclass(eq=False, kw_only=True)
    class Bumper(Monitor):
        kind = "bumper"
        default_component = "EPM"
        force: float = parameter(5.0)

        def _reset(self):
            pass

        def _check(self, sample):
            return None

    def always_fp(model, *, mdp=None, threshold=None, alpha=None):
        from vigia.sim import ConstantAction
        return ConstantAction(model, "FP", name="ALWAYS-FP")

    def greedy(model, **options):
        from vigia.solvers import value_iteration
        return value_iteration(model, **options)
"""


def test_plugins_join_the_registries_by_entry_point(plugin):
    plugin("""
        [vigia.monitors]
        bumper = vigia_plugin_demo:Bumper
        [vigia.decisors]
        ALWAYS-FP = vigia_plugin_demo:always_fp
        [vigia.solvers]
        greedy = vigia_plugin_demo:greedy
        """, MONITOR)
    assert list(MONITOR_KINDS)[-1] == "bumper" and MONITOR_KINDS.builtins[0] == "EPS"
    (bumper,) = build_monitors({"monitors": {"bump": {"kind": "bumper", "force": 2.0}}})
    assert bumper.name == "bump" and bumper.force == 2.0
    check_monitor(MONITOR_KINDS["bumper"])
    model = robot_model()
    assert make_decisor("ALWAYS-FP", model).decide(model.start).action == 0
    assert solve(model, "greedy").policy.shape == (128,)


def test_a_broken_or_clashing_plugin_is_a_config_error_naming_it(plugin):
    plugin("""
        [vigia.monitors]
        EPS = vigia_plugin_demo:Bumper
        [vigia.solvers]
        broken = vigia_plugin_demo:no_such_thing
        """, MONITOR)
    with pytest.raises(ConfigError, match=r"'EPS' of group 'vigia\.monitors'.*is taken"):
        list(MONITOR_KINDS)
    with pytest.raises(ConfigError, match=r"'broken' .*vigia_plugin_demo.* does not load"):
        solve(robot_model(), "comdp")


def test_unknown_names_suggest_the_closest():
    with pytest.raises(UnknownNameError, match="did you mean 'QMDP'"):
        make_decisor("QMPD", robot_model())
    with pytest.raises(UnknownNameError, match="did you mean 'hsvi'"):
        solve(robot_model(), "hsv")
    with pytest.raises(ConfigError, match="did you mean 'watchdog'"):
        build_monitors({"monitors": {"x": {"kind": "watchdgo"}}})


def test_registering_in_code():
    registry: Registry[int] = Registry("number", "vigia.no-such-group", {"one": 1})
    registry["two"] = 2
    assert dict(registry) == {"one": 1, "two": 2}
    with pytest.raises(ConfigError, match="vigia's own"):
        registry["one"] = 3
    del registry["two"]
    assert list(registry) == ["one"]
