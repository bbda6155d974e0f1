"""Reading configuration: TOML text, known keys with did-you-mean, numbers in range.

Every TOML file vigia reads (the monitors and supervisor config, explain scripts, bench
scenarios) goes through :func:`parse_toml` (of :mod:`vigia.core.io`, the reading boundary,
re-exported here), so a syntax error always names the file and its line; tables are
checked with :func:`check_keys`, numbers with :func:`in_range`. :func:`read_config` reads the
one config file of a run, whose sections ``[monitors.*]`` and ``[supervisor]`` the monitors and
the supervisor read.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from importlib import resources
from pathlib import Path

from vigia.core.io import parse_toml, read_text
from vigia.errors import ConfigError, did_you_mean

__all__ = ["DEFAULT_CONFIG", "SECTIONS", "check_keys", "in_range", "parse_toml", "read_config"]

#: The sections of a run's config file.
SECTIONS = ("monitors", "supervisor", "ros")
#: vigia's own config file, in its package data.
DEFAULT_CONFIG = "monitors.toml"


def check_keys(table: Mapping[str, object], known: Iterable[str], where: str,
               what: str = "key") -> None:
    """Raise :class:`ConfigError` at the first key of ``table`` not in ``known``, naming
    ``where``, the closest known key and all of them."""
    known = list(known)
    for key in table:
        if key not in known:
            raise ConfigError(f"{where}: unknown {what} {key!r}{did_you_mean(key, known)}; "
                              f"known: {', '.join(known)}")


def in_range(key: str, value: float, low: float = 0.0, high: float = math.inf) -> float:
    """``value`` as a float if it is a number strictly between ``low`` and ``high``, else a
    :class:`ConfigError` naming ``key``."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not low < value < high:
        bounds = f"above {low:g}" if high == math.inf else f"between {low:g} and {high:g}"
        raise ConfigError(f"{key} must be a number {bounds}, got {value!r}")
    return float(value)


def read_config(path: str | Path | None = None) -> tuple[dict[str, object], str]:
    """The parsed config file ``path`` (vigia's default config when ``None``) and its name."""
    if path is None:
        source = f"<vigia>/data/{DEFAULT_CONFIG}"
        text = read_text(resources.files("vigia") / "data" / DEFAULT_CONFIG, what="config")
    else:
        source = str(path)
        text = read_text(path, what="config")
    table = parse_toml(text, source)
    for key in table:
        if key not in SECTIONS:
            raise ConfigError(f"{source}: unknown section [{key}]{did_you_mean(key, SECTIONS)}; "
                              f"known: {', '.join(SECTIONS)}")
    return table, source


__all__ = ["DEFAULT_CONFIG", "SECTIONS", "check_keys", "in_range", "parse_toml", "read_config"]
