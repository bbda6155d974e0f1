"""Registries by name, open to plugins through Python entry points.

Each kind of plugin has one :class:`Registry`: vigia's monitor kinds (entry-point group
``vigia.monitors``), decision strategies (``vigia.decisors``) and solvers (``vigia.solvers``). A
registry maps a name to what makes the thing (a class or a factory): vigia's own first, in their
order, then those that installed packages declare, e.g. in a plugin's ``pyproject.toml``::

    [project.entry-points."vigia.monitors"]
    bumper = "my_robot.monitors:BumperMonitor"

A plugin is loaded when a registry is first read; a name already taken, or an entry point that
fails to load, is a :class:`~vigia.errors.ConfigError` naming the plugin's package. An unknown
name is an :class:`~vigia.errors.UnknownNameError` with a did-you-mean.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, MutableMapping
from importlib.metadata import entry_points
from typing import Generic, TypeVar

from vigia.errors import ConfigError, UnknownNameError

T = TypeVar("T")


class Registry(MutableMapping[str, T], Generic[T]):
    """Names to factories of one ``kind``: ``builtins``, the entry points of ``group``, and any
    registered in code (``registry[name] = factory``, e.g. by a test or an application)."""

    def __init__(self, kind: str, group: str, builtins: Mapping[str, T]) -> None:
        self.kind, self.group = kind, group
        self._builtins = dict(builtins)
        self._added: dict[str, T] = {}
        self._all: dict[str, T] | None = None

    def _entries(self) -> dict[str, T]:
        if self._all is None:
            found = {**self._builtins, **self._added}
            for point in sorted(entry_points(group=self.group), key=lambda p: p.name):
                where = f"entry point {point.name!r} of group {self.group!r} ({point.value}"
                where += f", package {point.dist.name})" if point.dist else ")"
                if point.name in found:
                    raise ConfigError(f"{where}: the {self.kind} name {point.name!r} is taken; "
                                      "rename the plugin's entry point")
                try:
                    found[point.name] = point.load()
                except Exception as error:  # a broken plugin names itself, not a traceback
                    raise ConfigError(f"{where} does not load: {type(error).__name__}: "
                                      f"{error}") from None
            self._all = found
        return self._all

    def refresh(self) -> None:
        """Read the entry points again (after installing a plugin in a running process)."""
        self._all = None

    @property
    def builtins(self) -> tuple[str, ...]:
        """vigia's own names, in their order."""
        return tuple(self._builtins)

    def __setitem__(self, name: str, factory: T) -> None:
        if name in self._builtins:
            raise ConfigError(f"{self.kind} {name!r} is vigia's own: register under another name")
        self._added[name] = factory
        self._entries()[name] = factory

    def __delitem__(self, name: str) -> None:
        if name not in self._added:
            raise UnknownNameError(f"{self.kind} registered in code", name, self._added)
        del self._added[name]
        del self._entries()[name]

    def __getitem__(self, name: str) -> T:
        entries = self._entries()
        if name not in entries:
            raise UnknownNameError(self.kind, name, entries)
        return entries[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries())

    def __len__(self) -> int:
        return len(self._entries())

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}, {self.group!r}, {list(self)})"


__all__ = ["Registry"]
