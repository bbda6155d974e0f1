"""Reading configuration: TOML text, known keys with did-you-mean, numbers in range.

Every TOML file vigia reads (the monitors and supervisor config, explain scripts, bench
scenarios) goes through :func:`parse_toml`, so a syntax error always names the file; tables are
checked with :func:`check_keys`, numbers with :func:`in_range`. :func:`read_config` reads the
one config file of a run, whose sections ``[monitors.*]`` and ``[supervisor]`` the monitors and
the supervisor read.
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Iterable, Mapping
from importlib import resources
from pathlib import Path
from typing import Any

from vigia.errors import ConfigError, did_you_mean

#: The sections of a run's config file.
SECTIONS = ("monitors", "supervisor")
#: vigia's own config file, in its package data.
DEFAULT_CONFIG = "monitors.toml"


def parse_toml(text: str, source: str) -> dict[str, Any]:
    """The table of TOML ``text``; a syntax error is a :class:`ConfigError` naming ``source``."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"{source}: not valid TOML: {error}") from None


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
        text = (resources.files("vigia") / "data" / DEFAULT_CONFIG).read_text("utf-8")
    else:
        source = str(path)
        try:
            text = Path(path).read_text(encoding="utf-8")
        except OSError as error:
            raise ConfigError(f"{source}: cannot read the config: {error.strerror}") from None
    table = parse_toml(text, source)
    for key in table:
        if key not in SECTIONS:
            raise ConfigError(f"{source}: unknown section [{key}]{did_you_mean(key, SECTIONS)}; "
                              f"known: {', '.join(SECTIONS)}")
    return table, source
