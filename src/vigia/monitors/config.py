"""Monitors chosen and configured by name in a TOML file.

Each table ``[monitors.NAME]`` makes one monitor. Its kind is ``NAME`` unless the table says
``kind = "..."`` (so one kind can run twice with different settings); every other key is a
parameter of that kind (see each class's docs), plus ``component`` (the observation component it
reports) and ``max_gap`` for all. A monitor left out of the file does not run. The file may also
hold a ``[supervisor]`` table (read by :class:`vigia.supervisor.SupervisorConfig`).
"""

from __future__ import annotations

from pathlib import Path

from vigia.core.config import DEFAULT_CONFIG, SECTIONS, read_config
from vigia.core.registry import Registry
from vigia.errors import ConfigError, did_you_mean
from vigia.monitors._epm import MotionProgressMonitor
from vigia.monitors._loop import LoopMonitor
from vigia.monitors._nopath import NoPathMonitor
from vigia.monitors._spin import SpinMonitor
from vigia.monitors._watchdog import Watchdog
from vigia.monitors.base import Monitor
from vigia.monitors.eps import ProgressMonitor

#: Every kind of monitor, by the name a config gives it: vigia's six, then plugins' (entry
#: points of group ``vigia.monitors``, each a :class:`Monitor` subclass).
MONITOR_KINDS: Registry[type[Monitor]] = Registry("monitor kind", "vigia.monitors", {
    cls.kind: cls
    for cls in (ProgressMonitor, MotionProgressMonitor, LoopMonitor, SpinMonitor, Watchdog,
                NoPathMonitor)
})
def build_monitors(table: dict[str, object], source: str = "<config>") -> list[Monitor]:
    """The monitors of a parsed config's ``[monitors.*]`` tables, in file order."""
    section = table.get("monitors", {})
    if not isinstance(section, dict):
        raise ConfigError(f"{source}: 'monitors' must be a table of [monitors.NAME] tables")
    built = []
    for name, settings in section.items():
        where = f"{source}: [monitors.{name}]"
        if not isinstance(settings, dict):
            raise ConfigError(f"{where} must be a table of parameters, got {settings!r}")
        settings = dict(settings)
        kind_name = settings.pop("kind", name)
        if kind_name not in MONITOR_KINDS:
            raise ConfigError(f"{where}: unknown monitor kind {kind_name!r}"
                              f"{did_you_mean(str(kind_name), MONITOR_KINDS)}; "
                              f"known: {', '.join(MONITOR_KINDS)}")
        kind = MONITOR_KINDS[kind_name]
        allowed = kind.parameters()
        for key in settings:
            if key not in allowed:
                raise ConfigError(f"{where}: unknown parameter {key!r}{did_you_mean(key, allowed)}"
                                  f" of {kind_name}; known: {', '.join(allowed)}")
        component = settings.get("component")
        if component is not None and not isinstance(component, str):
            raise ConfigError(f"{where}.component must be an observation component name, "
                              f"got {component!r}")
        try:
            built.append(kind(name=name, **settings))
        except ConfigError as error:
            raise ConfigError(f"{where}.{error}") from None
    return built


def load_monitors(path: str | Path | None = None) -> list[Monitor]:
    """The monitors configured in ``path`` (vigia's default config when ``None``)."""
    return build_monitors(*read_config(path))


__all__ = ["DEFAULT_CONFIG", "MONITOR_KINDS", "SECTIONS", "build_monitors", "load_monitors",
           "read_config"]
