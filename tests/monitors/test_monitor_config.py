"""Monitors by name from TOML: the default config, and every way a config can be wrong."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

from vigia.errors import ConfigError, ReadError
from vigia.monitors import (
    MONITOR_KINDS,
    LoopMonitor,
    Monitor,
    MotionProgressMonitor,
    NoPathMonitor,
    ProgressMonitor,
    SpinMonitor,
    Watchdog,
    load_monitors,
)
from vigia.monitors.base import parameter


def test_default_config_runs_the_six_monitors_with_documented_defaults():
    monitors = load_monitors()
    assert [(m.name, type(m), m.component) for m in monitors] == [
        ("EPS", ProgressMonitor, "EPS"), ("EPM", MotionProgressMonitor, "EPM"),
        ("LD", LoopMonitor, "LD"), ("SD", SpinMonitor, "SD"), ("NVP", NoPathMonitor, "NVP"),
        ("watchdog", Watchdog, "EPS")]
    for m in monitors:  # the file states the classes' defaults, no others
        assert m.settings() == type(m)(name=m.name).settings()


def test_a_kind_can_run_twice_under_two_names(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text('[monitors.EPS]\n[monitors.EPS-slow]\nkind = "EPS"\ntime_allowance = 30\n'
                    'component = "EPM"\n')
    fast, slow = load_monitors(path)
    assert (fast.name, fast.time_allowance, fast.component) == ("EPS", 10.0, "EPS")
    assert (slow.name, slow.time_allowance, slow.component) == ("EPS-slow", 30.0, "EPM")


@pytest.mark.parametrize(("text", "message"), [
    ("[monitors.EPZ]\n", r"m.toml: \[monitors.EPZ\]: unknown monitor kind 'EPZ' "
                         r"\(did you mean 'EPS'\?\); known: EPS, EPM, LD, SD, watchdog"),
    ('[monitors.slow]\nkind = "watchdg"\n', r"unknown monitor kind 'watchdg' \(did you mean "
                                            r"'watchdog'\?\)"),
    ("[monitors.LD]\nradus = 1.0\n", r"m.toml: \[monitors.LD\]: unknown parameter 'radus' "
                                     r"\(did you mean 'radius'\?\) of LD; known: radius, travel"),
    ("[monitors.EPS]\nradius = -0.5\n", r"m.toml: \[monitors.EPS\].radius must be a number "
                                        r"above 0, got -0.5"),
    ('[monitors.EPS]\nradius = "big"\n', r"radius must be a number above 0, got 'big'"),
    ("[monitors.EPM]\nratio = 1.5\n", r"\[monitors.EPM\].ratio must be a number between 0 and 1"),
    ("[monitors.SD]\ncomponent = 3\n", r"\[monitors.SD\].component must be an observation "
                                       r"component name, got 3"),
    ("[monitors]\nEPS = 1\n", r"\[monitors.EPS\] must be a table of parameters, got 1"),
    ("monitors = 2\n", r"'monitors' must be a table of \[monitors.NAME\] tables"),
    ("[monitor.EPS]\n", r"m.toml: unknown section \[monitor\] \(did you mean 'monitors'\?\)"),
    ("[monitors.EPS\nradius = 1\n", r"m.toml:1:14: not valid TOML: Expected .]. at the end"),
])
def test_bad_configs_name_file_key_and_fix(tmp_path, text, message):
    path = tmp_path / "m.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message):
        load_monitors(path)


def test_a_missing_config_file_is_a_read_error(tmp_path):
    with pytest.raises(ReadError, match=r"nothere.toml: cannot read the config: No such file"):
        load_monitors(tmp_path / "nothere.toml")


@dataclass(eq=False, kw_only=True)
class Battery(Monitor):
    """A monitor of another kind, as a user would add one."""

    kind = "battery"
    default_component = "EPS"
    low: float = parameter(0.2, high=1.0)

    def _reset(self) -> None:
        pass

    def _check(self, sample):  # type: ignore[no-untyped-def]
        return None


def test_a_new_kind_is_chosen_by_name_once_registered(tmp_path, monkeypatch):
    path = tmp_path / "m.toml"
    path.write_text("[monitors.battery]\nlow = 0.3\ncomponent = \"SD\"\n")
    with pytest.raises(ConfigError, match="unknown monitor kind 'battery'"):
        load_monitors(path)
    monkeypatch.setitem(MONITOR_KINDS, "battery", Battery)
    (battery,) = load_monitors(path)
    assert battery.settings() == {"low": 0.3, "component": "SD", "max_gap": 1.0}
    path.write_text("[monitors.battery]\nlwo = 0.3\n")
    with pytest.raises(ConfigError, match=r"unknown parameter 'lwo' \(did you mean 'low'\?\) of "
                                          r"battery; known: low, component, max_gap"):
        load_monitors(path)
