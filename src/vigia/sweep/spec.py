"""Sweep files: which numbers to vary, how, on what, with which decisors and seeds.

A sweep file is TOML::

    target = "evaluate"          # evaluate (the simulator), bench (scenario runs), scripts
    mode = "one-at-a-time"       # grid, random, one-at-a-time
    model = "robot"              # the factored model whose numbers vary (a file, or robot)
    decisors = ["MLS", "QMDP"]
    seeds = [0, 1]
    metric = "MLS/random"        # the column the tornado plot ranks (default: the first)

    [params]                     # model numbers by name (vigia.formats.numbers), or
    "transition NNP FP arise" = { scale = [0.5, 2] }     # monitor settings of the bench
    "observation EPM FP leak" = { values = [0.04, 0.16] }
    "monitors.EPS.time_allowance" = { values = [5, 20] }
    "observation *" = { scale = [0.5, 2] }               # every number a pattern matches,
    "*" = { scale = [0.8, 1.25] }                        # or all (one-at-a-time only)

    [evaluate]                   # episodes = 2000, starts = ["nominal", "random"]
    [bench]                      # scenarios = ["blocked-corridor"]
    [random]                     # samples = 20, seed = 0

``grid`` runs every combination of the values; ``random`` draws ``samples`` settings, each number
uniform between its values (log-uniform between its scaled values); ``one-at-a-time`` runs the
model as it is, then each number at each of its values with the others as they are.
"""

from __future__ import annotations

import fnmatch
import itertools
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vigia.core.config import check_keys
from vigia.core.io import parse_toml, read_text
from vigia.errors import ConfigError, UnknownNameError, did_you_mean
from vigia.formats.numbers import ModelNumber, model_numbers
from vigia.model.robot import robot_text

TARGETS = ("evaluate", "bench", "scripts")
MODES = ("grid", "random", "one-at-a-time")
MONITOR_PREFIX = "monitors."
_KEYS = ("target", "mode", "model", "decisors", "seeds", "metric", "params", "evaluate",
         "bench", "random", "description")
_SECTION_KEYS = {"evaluate": ("episodes", "starts"), "bench": ("scenarios",),
                 "random": ("samples", "seed")}


@dataclass(frozen=True)
class Param:
    """One number that varies: a model number or a monitor setting, and its values."""

    name: str
    values: tuple[float, ...]
    #: Values from ``scale`` (factors of the model's own number): random draws are log-uniform.
    scaled: bool = False


@dataclass(frozen=True)
class Setting:
    """One point of the sweep: the numbers changed from the model and config as they are."""

    index: int
    label: str
    values: tuple[tuple[str, float], ...]
    #: For one-at-a-time: the number changed and whether this is its low (-1) or high (+1) end.
    param: str | None = None
    side: int = 0


@dataclass(frozen=True)
class SweepSpec:
    """A parsed, checked sweep file."""

    target: str
    mode: str
    model: str
    model_text: str
    params: tuple[Param, ...]
    decisors: tuple[str, ...]
    seeds: tuple[int, ...]
    metric: str | None = None
    episodes: int = 2000
    starts: tuple[str, ...] = ("nominal", "random")
    scenarios: tuple[str, ...] = ()
    samples: int = 20
    sample_seed: int = 0
    description: str = ""
    source: str = "<sweep>"

    def settings(self) -> list[Setting]:
        """Every setting the sweep runs, in a fixed order (the table's)."""
        if self.mode == "one-at-a-time":
            found = [Setting(0, "as it is", ())]
            for p in self.params:
                for side, value in zip((-1, 1), sorted(p.values), strict=False):
                    found.append(Setting(len(found), f"{p.name} = {value:.6g}",
                                         ((p.name, value),), p.name, side))
            return found
        if self.mode == "grid":
            combos = itertools.product(*(p.values for p in self.params))
            return [Setting(i, ", ".join(f"{p.name} = {v:.6g}" for p, v in
                                         zip(self.params, c, strict=True)),
                            tuple((p.name, v) for p, v in zip(self.params, c, strict=True)))
                    for i, c in enumerate(combos)]
        rng = np.random.default_rng(self.sample_seed)
        found = []
        for i in range(self.samples):
            values = []
            for p in self.params:
                low, high = min(p.values), max(p.values)
                if p.scaled and low > 0:
                    value = float(math.exp(rng.uniform(math.log(low), math.log(high))))
                else:
                    value = float(rng.uniform(low, high))
                values.append((p.name, value))
            found.append(Setting(i, f"sample {i}", tuple(values)))
        return found


def read_spec(path: str | Path) -> SweepSpec:
    """The sweep file ``path``, checked; a bad file is a :class:`ConfigError` naming it."""
    source = str(path)
    table = parse_toml(read_text(path, what="sweep file"), source)
    try:
        return parse_spec(table, source)
    except ConfigError as error:
        raise ConfigError(f"{source}: {error}") from None


def parse_spec(table: dict[str, Any], source: str = "<sweep>") -> SweepSpec:
    """A :class:`SweepSpec` from a parsed TOML table."""
    check_keys(table, _KEYS, "the sweep file")
    target = _choice(table, "target", TARGETS, "evaluate")
    mode = _choice(table, "mode", MODES, "one-at-a-time")
    model = _get(table, "model", str, "robot")
    model_text = _model_text(model)
    numbers = {n.name: n for n in model_numbers(model_text)}
    params = _params(_get(table, "params", dict, {}), numbers, mode, target)
    if not params:
        raise ConfigError("[params] names no number to vary")
    default_decisors = ["MLS"]
    decisors = tuple(_strings(table, "decisors", default_decisors))
    seeds = tuple(_ints(table, "seeds", [0], low=0))
    sections = {}
    for name, keys in _SECTION_KEYS.items():
        section = _get(table, name, dict, {})
        check_keys(section, keys, f"[{name}]")
        sections[name] = section
    episodes = _int(sections["evaluate"], "episodes", 2000, low=2, where="evaluate.")
    starts = tuple(_strings(sections["evaluate"], "starts", ["nominal", "random"],
                            where="evaluate."))
    scenarios = tuple(_strings(sections["bench"], "scenarios", [], where="bench."))
    if target == "bench" and not scenarios:
        raise ConfigError("a bench sweep needs [bench] scenarios = [...]")
    samples = _int(sections["random"], "samples", 20, low=1, where="random.")
    sample_seed = _int(sections["random"], "seed", 0, low=0, where="random.")
    if any(p.name.startswith(MONITOR_PREFIX) for p in params) and target != "bench":
        raise ConfigError("monitor settings (monitors.NAME.KEY) vary only on the bench "
                          "(target = \"bench\")")
    spec = SweepSpec(target, mode, model, model_text, params, decisors, seeds,
                     _get(table, "metric", str, None), episodes, starts, scenarios, samples,
                     sample_seed, _get(table, "description", str, ""), source)
    if len(spec.settings()) * len(seeds) > 1_000_000:
        raise ConfigError(f"{len(spec.settings()) * len(seeds):,} runs: more than a million; "
                          "give fewer values or use mode = \"random\"")
    return spec


def _model_text(model: str) -> str:
    if model == "robot":
        return robot_text()
    return read_text(model, what="model")


def _params(table: dict[str, Any], numbers: dict[str, ModelNumber], mode: str, target: str
            ) -> tuple[Param, ...]:
    found: list[Param] = []
    for name, entry in table.items():
        where = f"params.{name!r}"
        if not isinstance(entry, dict):
            raise ConfigError(f"{where} must be a table: {{ values = [...] }} or "
                              "{ scale = [low, high] }")
        check_keys(entry, ("values", "scale"), where)
        if ("values" in entry) == ("scale" in entry):
            raise ConfigError(f"{where} needs exactly one of 'values' and 'scale'")
        key = "values" if "values" in entry else "scale"
        given = _floats(entry, key, where=f"{where}.")
        if not given:
            raise ConfigError(f"{where}.{key} is empty")
        if mode == "one-at-a-time" and len(given) != 2:
            raise ConfigError(f"{where}.{key}: one-at-a-time takes two values, a low and a "
                              f"high end, got {len(given)}")
        if any(c in name for c in "*?["):
            if key != "scale" or mode != "one-at-a-time":
                raise ConfigError(f"{where}: a pattern of names varies only by scale, "
                                  "one at a time")
            matched = [n for n in numbers.values() if fnmatch.fnmatchcase(n.name, name)
                       and n.value != 0 and n.name != "discount"]
            if not matched:
                raise ConfigError(f"{where}: the pattern matches no nonzero number of the model")
            found.extend(_scaled(n, given) for n in matched)
        elif name.startswith(MONITOR_PREFIX):
            if key == "scale" or name.count(".") != 2:
                raise ConfigError(f"{where}: a monitor setting is monitors.NAME.KEY and takes "
                                  "values (its default lives in the monitor config)")
            found.append(Param(name, tuple(given)))
        elif name not in numbers:
            raise UnknownNameError("number of the model (see vigia sweep --numbers)", name,
                                   numbers)
        else:
            found.append(_scaled(numbers[name], given) if key == "scale"
                         else Param(name, tuple(given)))
    return tuple(found)


def _scaled(number: ModelNumber, factors: list[float]) -> Param:
    """``number`` times each factor; a probability stays at most 1."""
    values = [number.value * f for f in factors]
    if number.is_probability:
        values = [min(v, 1.0) for v in values]
    return Param(number.name, tuple(values), scaled=True)


def _get(table: dict[str, Any], key: str, kind: type, default: Any, where: str = "") -> Any:
    value = table.get(key, default)
    if value is not None and not isinstance(value, kind):
        raise ConfigError(f"{where}{key} must be a {kind.__name__}, got {value!r}")
    return value


def _choice(table: dict[str, Any], key: str, choices: tuple[str, ...], default: str) -> str:
    value = _get(table, key, str, default)
    if value not in choices:
        raise ConfigError(f"{key} = {value!r}{did_you_mean(value, choices)}; known: "
                          f"{', '.join(choices)}")
    return value


def _strings(table: dict[str, Any], key: str, default: list[str], where: str = "") -> list[str]:
    value = _get(table, key, list, default, where)
    if not all(isinstance(v, str) for v in value):
        raise ConfigError(f"{where}{key} must be a list of names, got {value!r}")
    return value


def _floats(table: dict[str, Any], key: str, where: str) -> list[float]:
    value = _get(table, key, list, [], where)
    out = []
    for v in value:
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise ConfigError(f"{where}{key} must be finite numbers, got {v!r}")
        out.append(float(v))
    return out


def _ints(table: dict[str, Any], key: str, default: list[int], low: int) -> list[int]:
    value = _get(table, key, list, default)
    if not value or not all(type(v) is int and v >= low for v in value):
        raise ConfigError(f"{key} must be a non-empty list of integers >= {low}, got {value!r}")
    return value


def _int(table: dict[str, Any], key: str, default: int, low: int, where: str) -> int:
    value = table.get(key, default)
    if type(value) is not int or value < low:
        raise ConfigError(f"{where}{key} must be an integer >= {low}, got {value!r}")
    return value
