"""Scenario files: TOML in ``vigia/data/scenarios/``, one situation of the paper's each.

A scenario names its floor (a ``.map`` file beside it), the start place and heading, the goals in
order, the obstacles that are not on the robot's map, timed faults, and optional tables that
override the bench's defaults (``[robot]``, ``[localization]``, ``[controller]``,
``[behaviors]``) and vigia's default supervision config (``[monitors.NAME]`` tables are merged
key by key into the defaults; ``[supervisor]`` likewise). ``[expect]`` states how the run should
end and which actions it should take in order; benchmarks/bench_nav.py checks it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from vigia.bench.behaviors import BehaviorSpec
from vigia.bench.controller import ControllerSpec
from vigia.bench.floor import Floor, read_floor
from vigia.bench.localization import LocalizationSpec
from vigia.bench.simulation import Obstacle, RobotSpec
from vigia.core.io import parse_toml, read_text
from vigia.errors import ConfigError, UnknownNameError, did_you_mean
from vigia.monitors.config import read_config

FAULT_KINDS = ("motor", "kidnap", "heading", "wrong-way")
ENDINGS = ("reached", "GU")
_TOP_KEYS = ("description", "floor", "start", "heading", "goals", "time_limit", "step_time",
             "expect", "obstacles", "faults", "robot", "localization", "controller",
             "behaviors", "monitors", "supervisor")


@dataclass(frozen=True)
class Fault:
    """Something that goes wrong at time ``at``: the motor drops to ``factor`` of its speed
    (until Send Help), the robot is carried to ``place`` facing ``heading`` degrees (a kidnap),
    the localization turns its estimate by ``heading`` degrees, or the controller follows a
    stale route back to the start (``wrong-way``) while the plan it publishes is right."""

    kind: str
    at: float
    factor: float = 1.0
    place: str | None = None
    heading: float = 0.0

    def describe(self) -> str:
        if self.kind == "motor":
            return f"motor at {self.factor:.0%}"
        if self.kind == "kidnap":
            return f"kidnapped to {self.place!r}"
        if self.kind == "wrong-way":
            return "follows a stale route"
        return f"estimate turned {self.heading:g} deg"


@dataclass(frozen=True)
class Expectation:
    """How the run should end (``reached``: at every goal; ``GU``: its task given up) and the
    actions that must appear in this order among its recovery actions."""

    ends: str = "reached"
    actions: tuple[str, ...] = ()


@dataclass(frozen=True, eq=False)
class Scenario:
    name: str
    description: str
    floor: Floor
    start: tuple[float, float, float]
    goals: tuple[str, ...]
    obstacles: tuple[Obstacle, ...] = ()
    faults: tuple[Fault, ...] = ()
    time_limit: float = 300.0
    step_time: float = 0.1
    robot: RobotSpec = field(default_factory=RobotSpec)
    localization: LocalizationSpec = field(default_factory=LocalizationSpec)
    controller: ControllerSpec = field(default_factory=ControllerSpec)
    behaviors: BehaviorSpec = field(default_factory=BehaviorSpec)
    #: The supervision config (``monitors`` and ``supervisor`` tables) for vigia's config reader.
    config: dict[str, Any] = field(default_factory=dict)
    expect: Expectation = Expectation()
    source: str = "<scenario>"


def _folder() -> Path:
    return Path(str(resources.files("vigia") / "data" / "scenarios"))


def scenario_names() -> list[str]:
    """The names of the embedded scenarios, sorted."""
    return sorted(p.stem for p in _folder().glob("*.toml"))


def scenario_path(name: str) -> Path:
    """The file of scenario ``name`` (an embedded name or a path to a ``.toml`` file)."""
    if name.endswith(".toml"):
        path = Path(name)
        if not path.is_file():
            raise ConfigError(f"{name}: no such scenario file")
        return path
    if name not in scenario_names():
        raise UnknownNameError("scenario", name, scenario_names())
    return _folder() / f"{name}.toml"


def load_scenario(name: str) -> Scenario:
    """The scenario ``name`` (embedded, or a ``.toml`` path), checked; bad files raise
    :class:`ConfigError` naming the file and the key."""
    path = scenario_path(name)
    source = str(path)
    table = parse_toml(read_text(path, what="scenario"), source)
    try:
        return _scenario(path.stem, table, source, path.parent)
    except ConfigError as error:
        raise ConfigError(f"{source}: {error}") from None


def _scenario(name: str, table: dict[str, Any], source: str, folder: Path) -> Scenario:
    _check_keys(table, _TOP_KEYS)
    floor_name = _get(table, "floor", str, "office")
    floor_file = folder / f"{floor_name}.map"
    if not floor_file.is_file():
        raise ConfigError(f"floor {floor_name!r}: there is no {floor_file.name} beside the file")
    floor = read_floor(floor_file)
    goals = tuple(_get(table, "goals", list))
    if not goals or not all(isinstance(g, str) for g in goals):
        raise ConfigError(f"goals must be a non-empty list of place letters, got {list(goals)!r}")
    try:
        start = floor.place(_get(table, "start", str))
        for goal in goals:
            floor.place(goal)
    except UnknownNameError as error:
        raise ConfigError(str(error)) from None
    heading = math.radians(_number(table, "heading", 0.0, low=-360.0, high=360.0))
    obstacles = tuple(_obstacle(o, i) for i, o in enumerate(_get(table, "obstacles", list, [])))
    faults = tuple(_fault(f, i, floor) for i, f in enumerate(_get(table, "faults", list, [])))
    expect_table = _get(table, "expect", dict, {})
    _check_keys(expect_table, ("ends", "actions"), "expect.")
    expect = Expectation(
        ends=_choice(expect_table, "ends", ENDINGS, "reached", "expect."),
        actions=tuple(_get(expect_table, "actions", list, [], "expect.")))
    return Scenario(
        name=name,
        description=_get(table, "description", str, ""),
        floor=floor,
        start=(start[0], start[1], heading),
        goals=goals,
        obstacles=obstacles,
        faults=faults,
        time_limit=_number(table, "time_limit", 300.0),
        step_time=_number(table, "step_time", 0.1, low=0.001, high=1.0),
        robot=_override(RobotSpec(), table, "robot"),
        localization=_override(LocalizationSpec(), table, "localization"),
        controller=_override(ControllerSpec(), table, "controller"),
        behaviors=_override(BehaviorSpec(), table, "behaviors"),
        config=_supervision_config(table),
        expect=expect,
        source=source,
    )


def _supervision_config(table: dict[str, Any]) -> dict[str, Any]:
    """vigia's default config, the scenario's ``[monitors.*]`` and ``[supervisor]`` merged in."""
    config, _ = read_config(None)
    merged = {section: {k: (dict(v) if isinstance(v, dict) else v) for k, v in body.items()}
              for section, body in config.items()}
    for section in ("monitors", "supervisor"):
        for key, value in _get(table, section, dict, {}).items():
            body = merged.setdefault(section, {})
            if section == "monitors" and isinstance(value, dict):
                body.setdefault(key, {}).update(value)
            else:
                body[key] = value
    return merged


def _check_keys(table: dict[str, Any], known: Sequence[str], prefix: str = "") -> None:
    """Refuse a key of ``table`` not in ``known`` (a misspelt one would be silently ignored)."""
    for key in table:
        if key not in known:
            shown = f"{prefix}{key}" if prefix else repr(key)
            raise ConfigError(f"unknown key {shown}{did_you_mean(key, known)}; "
                              f"known: {', '.join(known)}")


def _field_names(spec: Any) -> list[str]:
    """The fields of a dataclass (or of its instance): the keys its table may have."""
    return [f.name for f in dataclasses.fields(spec)]


def _get(table: dict[str, Any], key: str, kind: type, default: Any = None,
         prefix: str = "") -> Any:
    if key not in table:
        if default is None:
            raise ConfigError(f"missing key {prefix}{key}")
        return default
    value = table[key]
    if not isinstance(value, kind):
        raise ConfigError(f"{prefix}{key} must be a {kind.__name__}, got {value!r}")
    return value


def _number(table: dict[str, Any], key: str, default: float | None = None, *, low: float = 0.0,
            high: float = math.inf, prefix: str = "") -> float:
    value = table.get(key, default)
    if value is None:
        raise ConfigError(f"missing key {prefix}{key}")
    if isinstance(value, bool) or not isinstance(value, int | float) or not low <= value <= high:
        raise ConfigError(f"{prefix}{key} must be a number from {low:g} to {high:g}, "
                          f"got {value!r}")
    return float(value)


def _choice(table: dict[str, Any], key: str, choices: tuple[str, ...], default: str,
            prefix: str = "") -> str:
    value = table.get(key, default)
    if value not in choices:
        raise ConfigError(f"{prefix}{key} must be one of {', '.join(choices)}, got {value!r}"
                          f"{did_you_mean(str(value), choices)}")
    return str(value)


def _obstacle(table: Any, index: int) -> Obstacle:
    prefix = f"obstacles[{index}]."
    if not isinstance(table, dict):
        raise ConfigError(f"obstacles[{index}] must be a table")
    _check_keys(table, _field_names(Obstacle), prefix)
    box = _get(table, "box", list, prefix=prefix)
    if len(box) != 4 or not all(isinstance(v, int | float) for v in box) \
            or not (box[0] < box[2] and box[1] < box[3]):
        raise ConfigError(f"{prefix}box must be [x0, y0, x1, y1] with x0 < x1 and y0 < y1, "
                          f"got {box!r}")
    return Obstacle(tuple(float(v) for v in box), bool(_get(table, "visible", bool, True, prefix)),
                    _get(table, "name", str, f"obstacle {index}", prefix))


def _fault(table: Any, index: int, floor: Floor) -> Fault:
    prefix = f"faults[{index}]."
    if not isinstance(table, dict):
        raise ConfigError(f"faults[{index}] must be a table")
    _check_keys(table, _field_names(Fault), prefix)
    kind = _choice(table, "kind", FAULT_KINDS, "", prefix)
    fault = Fault(kind, _number(table, "at", prefix=prefix),
                  factor=_number(table, "factor", 1.0, high=1.0, prefix=prefix),
                  place=table.get("place"),
                  heading=_number(table, "heading", 0.0, low=-360.0, high=360.0, prefix=prefix))
    if kind == "kidnap":
        if not isinstance(fault.place, str):
            raise ConfigError(f"{prefix}place must name the place the robot is carried to")
        try:
            floor.place(fault.place)
        except UnknownNameError as error:
            raise ConfigError(f"{prefix}place: {error}") from None
    return fault


def _override(default: Any, table: dict[str, Any], section: str) -> Any:
    """``default`` (a dataclass) with the numbers of ``[section]`` put in, each checked."""
    body = _get(table, section, dict, {})
    _check_keys(body, _field_names(default), f"{section}.")
    changes: dict[str, Any] = {}
    for key, value in body.items():
        current = getattr(default, key)
        if isinstance(current, tuple):
            if not isinstance(value, list) or len(value) != len(current) or not all(
                    isinstance(v, int | float) and not isinstance(v, bool) for v in value):
                raise ConfigError(f"{section}.{key} must be a list of {len(current)} numbers, "
                                  f"got {value!r}")
            changes[key] = tuple(float(v) for v in value)
        elif type(current) is int:
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ConfigError(f"{section}.{key} must be a positive integer, got {value!r}")
            changes[key] = value
        else:
            changes[key] = _number(body, key, low=-math.inf, prefix=f"{section}.")
    return dataclasses.replace(default, **changes)
