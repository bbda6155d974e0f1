"""Scenario files: TOML, one situation each; the language is documented in docs/bench.md.

A scenario names its floor (``floor = "office"``: ``office.map`` beside the file; or a path to a
``.map`` file relative to it, with ``cell`` its cell size in metres), the start place and heading,
the goals in order, the obstacles that are not on the robot's map, events (``[[faults]]``: a
motor fault, a kidnap, a jump of the pose estimate, a stale route, an obstacle that appears,
disappears or moves) each triggered at a time, at a place, after a task or after a recovery,
optional tables that override the bench's defaults (``[robot]``, ``[localization]``,
``[controller]``, ``[behaviors]``) and vigia's default supervision config (``[monitors.NAME]``
tables are merged key by key into the defaults; ``[supervisor]`` likewise), ``[expect]`` (how the
run and each task should end, which recoveries, in which order, or none at all; the benchmark
scores each clause) and its ``split``: ``tuning`` (may be looked at while changing the model or
the bench) or ``evaluation`` (held out, for reporting only). Every error names ``FILE:LINE:COL``.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from vigia.bench.behaviors import BEHAVIORS, BehaviorSpec
from vigia.bench.controller import ControllerSpec
from vigia.bench.floor import Floor, read_floor
from vigia.bench.localization import LocalizationSpec
from vigia.bench.simulation import Obstacle, RobotSpec
from vigia.core.io import parse_toml, read_text
from vigia.errors import ConfigError, ParseError, UnknownNameError, did_you_mean
from vigia.monitors.config import read_config

#: ``heading`` is the old name of a ``jump`` that only turns the estimate; both mean the same.
FAULT_KINDS = ("motor", "kidnap", "jump", "heading", "wrong-way", "appear", "disappear", "move")
OBSTACLE_EVENTS = ("appear", "disappear", "move")
ENDINGS = ("reached", "GU")
#: How one task can end: the navigation's endings, and ``unfinished`` at the time limit.
TASK_ENDINGS = ("reached", "abandoned", "wrong-place", "unfinished")
SPLITS = ("tuning", "evaluation")
TRIGGERS = ("at", "near", "after_task", "after_recovery")
ANY_RECOVERY = "any"
DEFAULT_CELL = 0.5
_TOP_KEYS = ("description", "split", "floor", "cell", "start", "heading", "goals", "time_limit",
             "step_time", "expect", "obstacles", "faults", "robot", "localization", "controller",
             "behaviors", "monitors", "supervisor")
_EXPECT_KEYS = ("ends", "actions", "first", "no_recovery", "tasks")
_FAULT_KEYS = ("kind", *TRIGGERS, "radius", "delay", "factor", "place", "pose", "heading", "dx",
               "dy", "obstacle", "by", "speed")


@dataclass(frozen=True)
class Trigger:
    """When an event happens, ``delay`` s after the first moment that: the clock reads ``at``;
    the robot truly is within ``radius`` m of ``near``; ``after_task`` tasks have ended; a
    recovery named ``after_recovery`` (or ``any``) has ended."""

    at: float | None = None
    near: tuple[float, float] | None = None
    radius: float = 1.0
    after_task: int | None = None
    after_recovery: str | None = None
    delay: float = 0.0

    def describe(self) -> str:
        if self.at is not None:
            return f"at {self.at:g} s"
        if self.near is not None:
            return f"within {self.radius:g} m of ({self.near[0]:g}, {self.near[1]:g})"
        if self.after_task is not None:
            return f"after task {self.after_task}"
        return f"after recovery {self.after_recovery}"


@dataclass(frozen=True)
class Fault:
    """Something that happens during a run, when ``trigger`` says: the motor drops to ``factor``
    of its speed (until Send Help); the robot is carried to ``to`` facing ``heading`` degrees (a
    kidnap); the localization's estimate jumps by ``(dx, dy)`` m and ``heading`` degrees in the
    map frame (``jump``, ``heading``); the controller follows a stale route back to the start
    (``wrong-way``) while the plan it publishes is right; the obstacle named ``obstacle``
    appears (absent until then), disappears, or moves ``by`` ``(dx, dy)`` m at ``speed`` m/s
    (at once when 0)."""

    kind: str
    trigger: Trigger = Trigger(at=0.0)
    factor: float = 1.0
    place: str | None = None
    to: tuple[float, float] | None = None
    heading: float = 0.0
    dx: float = 0.0
    dy: float = 0.0
    obstacle: str | None = None
    by: tuple[float, float] = (0.0, 0.0)
    speed: float = 0.0

    @property
    def at(self) -> float | None:
        """The time the event is due at, where its trigger is a time."""
        return None if self.trigger.at is None else self.trigger.at + self.trigger.delay

    def describe(self) -> str:
        if self.kind == "motor":
            return f"motor at {self.factor:.0%}"
        if self.kind == "kidnap":
            return f"kidnapped to {self.place!r}" if self.place else "kidnapped"
        if self.kind == "wrong-way":
            return "follows a stale route"
        if self.kind in OBSTACLE_EVENTS:
            return f"{self.obstacle} {'moves' if self.kind == 'move' else self.kind + 's'}"
        if self.dx or self.dy:
            return f"estimate jumped ({self.dx:g}, {self.dy:g}) m, {self.heading:g} deg"
        return f"estimate turned {self.heading:g} deg"


@dataclass(frozen=True)
class Expectation:
    """What a good run does, each clause scored on its own: the run ``ends`` (``reached``: at
    every goal; ``GU``: every task ended, one given up); ``actions`` appear in this order among
    its recoveries; the ``first`` recovery is this one; ``no_recovery`` at all; ``tasks``: how
    each task ends, in order."""

    ends: str | None = "reached"
    actions: tuple[str, ...] = ()
    first: str | None = None
    no_recovery: bool = False
    tasks: tuple[str, ...] | None = None

    def check(self, ending: str, tasks: Sequence[str], recoveries: Sequence[str]
              ) -> dict[str, bool]:
        """Each stated clause and whether the run met it; ``tasks`` are the tasks' endings
        (missing ones are ``unfinished``), ``recoveries`` the recovery actions in order."""
        held: dict[str, bool] = {}
        if self.ends is not None:
            held["ends"] = ending == self.ends
        if self.actions:
            taken = iter(recoveries)
            held["actions"] = all(a in taken for a in self.actions)
        if self.first is not None:
            held["first"] = bool(recoveries) and recoveries[0] == self.first
        if self.no_recovery:
            held["no_recovery"] = not recoveries
        if self.tasks is not None:
            done = list(tasks) + ["unfinished"] * (len(self.tasks) - len(tasks))
            held["tasks"] = tuple(done) == self.tasks
        return held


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
    split: str = "tuning"
    source: str = "<scenario>"

    @property
    def absent_at_start(self) -> frozenset[str]:
        """The obstacles an ``appear`` event brings: absent until it happens."""
        return frozenset(f.obstacle for f in self.faults if f.kind == "appear" and f.obstacle)


def _folder() -> Path:
    return Path(str(resources.files("vigia") / "data" / "scenarios"))


def scenario_names(split: str | None = None) -> list[str]:
    """The names of the embedded scenarios (of ``split`` only, when given), sorted."""
    names = sorted(p.stem for p in _folder().glob("*.toml"))
    if split is None:
        return names
    if split not in SPLITS:
        raise UnknownNameError("split", split, SPLITS)
    return [n for n in names if load_scenario(n).split == split]


def scenario_path(name: str) -> Path:
    """The file of scenario ``name`` (an embedded name or a path to a ``.toml`` file)."""
    if name.endswith(".toml"):
        path = Path(name)
        if not os.path.isfile(path):
            raise ConfigError(f"{name}: no such scenario file")
        return path
    if name not in scenario_names():
        raise UnknownNameError("scenario", name, scenario_names())
    return _folder() / f"{name}.toml"


def load_scenario(name: str) -> Scenario:
    """The scenario ``name`` (embedded, or a ``.toml`` path), checked; bad files raise
    :class:`ConfigError` naming ``FILE:LINE:COL``, the key and what it should be."""
    path = scenario_path(name)
    source = str(path)
    text = read_text(path, what="scenario")
    table = parse_toml(text, source)
    return _scenario(path.stem, _Table(table, (), _Where(source, text)), path.parent)


class _Where:
    """Where each key of a TOML text is: ``(line, col)`` by key path (``("faults", 0, "kind")``),
    from the text's table headers and ``key =`` lines, so an error can name ``FILE:LINE:COL``."""

    def __init__(self, source: str, text: str) -> None:
        self.source = source
        self.keys: dict[tuple[str | int, ...], tuple[int, int]] = {}
        arrays: dict[tuple[str | int, ...], int] = {}
        prefix: tuple[str | int, ...] = ()
        for number, line in enumerate(text.splitlines(), start=1):
            stripped = line.strip()
            col = len(line) - len(line.lstrip()) + 1
            header = re.match(r"(\[\[?)\s*([^\]]+?)\s*\]", stripped)
            if header:
                path = self._resolve(_dotted(header[2]), arrays)
                if header[1] == "[[":
                    arrays[path] = arrays.get(path, -1) + 1
                    path = (*path, arrays[path])
                prefix = path
                self.keys.setdefault(path, (number, col))
                continue
            key = re.match(r"([A-Za-z0-9_\-]+(?:\s*\.\s*[A-Za-z0-9_\-]+)*)\s*=", stripped)
            if key:
                self.keys.setdefault((*prefix, *_dotted(key[1])), (number, col))

    @staticmethod
    def _resolve(path: tuple[str, ...], arrays: dict[tuple[str | int, ...], int]
                 ) -> tuple[str | int, ...]:
        """``path`` with the current index put in after each array of tables above its end."""
        out: tuple[str | int, ...] = ()
        for part in path[:-1]:
            out = (*out, part)
            if out in arrays:
                out = (*out, arrays[out])
        return (*out, path[-1])

    def error(self, path: tuple[str | int, ...], message: str) -> ConfigError:
        """A :class:`ConfigError` at the key ``path`` (or the nearest table around it)."""
        for n in range(len(path), -1, -1):
            if path[:n] in self.keys:
                line, col = self.keys[path[:n]]
                return ConfigError(f"{self.source}:{line}:{col}: {message}")
        return ConfigError(f"{self.source}:1:1: {message}")


def _dotted(text: str) -> tuple[str, ...]:
    return tuple(part.strip().strip("\"'") for part in text.split("."))


def _name(path: tuple[str | int, ...]) -> str:
    """``faults[0].kind`` for the path ``("faults", 0, "kind")``."""
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else part)
    return out


class _Table:
    """One table of a scenario file being read: typed getters whose errors say where."""

    def __init__(self, body: dict[str, Any], path: tuple[str | int, ...], where: _Where) -> None:
        self.body, self.path, self.where = body, path, where

    def __contains__(self, key: str) -> bool:
        return key in self.body

    def error(self, key: str | None, message: str) -> ConfigError:
        return self.where.error(self.path if key is None else (*self.path, key), message)

    def label(self, key: str) -> str:
        return _name((*self.path, key))

    def check_keys(self, known: Sequence[str]) -> None:
        """Refuse a key not in ``known`` (a misspelt one would be silently ignored)."""
        for key in self.body:
            if key not in known:
                shown = self.label(key) if self.path else repr(key)
                raise self.error(key, f"unknown key {shown}{did_you_mean(key, known)}; "
                                      f"known: {', '.join(known)}")

    def get(self, key: str, kind: type | tuple[type, ...], default: Any = None) -> Any:
        if key not in self.body:
            if default is None:
                raise self.error(None, f"missing key {self.label(key)}")
            return default
        value = self.body[key]
        if not isinstance(value, kind):
            names = kind.__name__ if isinstance(kind, type) else " or ".join(
                k.__name__ for k in kind)
            raise self.error(key, f"{self.label(key)} must be a {names}, got {value!r}")
        return value

    def number(self, key: str, default: float | None = None, *, low: float = 0.0,
               high: float = math.inf) -> float:
        """A finite number from ``low`` to ``high``."""
        value = self.body.get(key, default)
        if value is None:
            raise self.error(None, f"missing key {self.label(key)}")
        if not _finite(value) or not low <= value <= high:
            bounds = (f" from {low:g}" if low > -math.inf else "") + (
                f" to {high:g}" if high < math.inf else "")
            raise self.error(key, f"{self.label(key)} must be a finite number{bounds}, "
                                  f"got {value!r}")
        return float(value)

    def numbers(self, key: str, count: int, default: tuple[float, ...] | None = None
                ) -> tuple[float, ...]:
        """A list of ``count`` finite numbers."""
        value = self.body.get(key, default)
        if value is None:
            raise self.error(None, f"missing key {self.label(key)}")
        if not isinstance(value, list | tuple) or len(value) != count or not all(
                _finite(v) for v in value):
            raise self.error(key, f"{self.label(key)} must be a list of {count} finite numbers, "
                                  f"got {value!r}")
        return tuple(float(v) for v in value)

    def choice(self, key: str, choices: Sequence[str], default: str | None) -> str:
        value = self.body.get(key, default)
        if value is None:
            raise self.error(None, f"missing key {self.label(key)}")
        if value not in choices:
            raise self.error(key, f"{self.label(key)} must be one of {', '.join(choices)}, got "
                                  f"{value!r}{did_you_mean(str(value), choices)}")
        return str(value)

    def table(self, key: str) -> _Table:
        return _Table(self.get(key, dict, {}), (*self.path, key), self.where)

    def tables(self, key: str) -> list[_Table]:
        """The array of tables ``[[key]]``."""
        out = []
        for i, body in enumerate(self.get(key, list, [])):
            if not isinstance(body, dict):
                raise self.error(key, f"{self.label(key)}[{i}] must be a table")
            out.append(_Table(body, (*self.path, key, i), self.where))
        return out


def _finite(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _scenario(name: str, table: _Table, folder: Path) -> Scenario:
    table.check_keys(_TOP_KEYS)
    floor = _floor(table, folder)

    def place(t: _Table, key: str, value: Any) -> tuple[float, float]:
        if not isinstance(value, str):
            raise t.error(key, f"{t.label(key)} must name a place letter, got {value!r}")
        try:
            return floor.place(value)
        except UnknownNameError as error:
            raise t.error(key, f"{t.label(key)}: {error}") from None

    goals = table.get("goals", list)
    if not goals or not all(isinstance(g, str) for g in goals):
        raise table.error("goals", f"goals must be a non-empty list of place letters, got "
                                   f"{goals!r}")
    for goal in goals:
        place(table, "goals", goal)
    start = place(table, "start", table.get("start", str))
    heading = math.radians(table.number("heading", 0.0, low=-360.0, high=360.0))
    obstacles = tuple(_obstacle(t, i) for i, t in enumerate(table.tables("obstacles")))
    faults = tuple(_fault(t, floor, obstacles, place) for t in table.tables("faults"))
    expect = _expect(table.table("expect"), len(goals))
    return Scenario(
        name=name,
        description=table.get("description", str, ""),
        floor=floor,
        start=(start[0], start[1], heading),
        goals=tuple(goals),
        obstacles=obstacles,
        faults=faults,
        time_limit=table.number("time_limit", 300.0),
        step_time=table.number("step_time", 0.1, low=0.001, high=1.0),
        robot=_override(RobotSpec(), table.table("robot")),
        localization=_override(LocalizationSpec(), table.table("localization")),
        controller=_override(ControllerSpec(), table.table("controller")),
        behaviors=_override(BehaviorSpec(), table.table("behaviors")),
        config=_supervision_config(table),
        expect=expect,
        split=table.choice("split", SPLITS, "tuning"),
        source=table.where.source,
    )


def _floor(table: _Table, folder: Path) -> Floor:
    """``floor = "office"`` is ``office.map`` beside the file; a name with a ``/`` or ending in
    ``.map`` is a path relative to the file's folder; ``cell`` is its cell size in metres."""
    name = table.get("floor", str, "office")
    cell = table.number("cell", DEFAULT_CELL, low=0.05, high=5.0)
    by_path = name.endswith(".map") or "/" in name
    path = folder / name if by_path else folder / f"{name}.map"
    if not os.path.isfile(path):  # False for a name too long too (Path.is_file raises then)
        shown = f"{path}" if by_path else f"{path.name} beside the file"
        raise table.error("floor", f"floor {name!r}: there is no {shown}")
    try:
        return read_floor(path, cell=cell)
    except ParseError as error:  # read_floor reads through vigia.core.io: all else is typed
        raise table.error("floor", f"floor {name!r}: {error}") from None


def _supervision_config(table: _Table) -> dict[str, Any]:
    """vigia's default config, the scenario's ``[monitors.*]`` and ``[supervisor]`` merged in."""
    config, _ = read_config(None)
    merged = {section: {k: (dict(v) if isinstance(v, dict) else v) for k, v in body.items()}
              for section, body in config.items()}
    for section in ("monitors", "supervisor"):
        for key, value in table.get(section, dict, {}).items():
            body = merged.setdefault(section, {})
            if section == "monitors" and isinstance(value, dict):
                body.setdefault(key, {}).update(value)
            else:
                body[key] = value
    return merged


def _expect(table: _Table, goals: int) -> Expectation:
    table.check_keys(_EXPECT_KEYS)
    recovery = (*sorted(a for a in BEHAVIORS if a != "FP"),)
    actions = table.get("actions", list, [])
    for action in actions:
        if action not in recovery:
            raise table.error("actions", f"expect.actions: {action!r} is no recovery action"
                                         f"{did_you_mean(str(action), recovery)}; known: "
                                         f"{', '.join(recovery)}")
    tasks = None
    if "tasks" in table:
        tasks = table.get("tasks", list)
        if len(tasks) != goals or not all(t in TASK_ENDINGS for t in tasks):
            raise table.error("tasks", f"expect.tasks must give one of {', '.join(TASK_ENDINGS)} "
                                       f"for each of the {goals} goals, got {tasks!r}")
    no_recovery = table.get("no_recovery", bool, False)
    first = table.choice("first", recovery, None) if "first" in table else None
    if no_recovery and (actions or first):
        raise table.error("no_recovery", "expect.no_recovery contradicts expect.actions and "
                                         "expect.first: say one")
    ends = table.choice("ends", ENDINGS, None) if "ends" in table else None
    if ends is None and tasks is None:
        ends = "reached"  # the meaning of a file that says nothing about the ending
    return Expectation(ends=ends, actions=tuple(actions), first=first, no_recovery=no_recovery,
                       tasks=None if tasks is None else tuple(tasks))


def _obstacle(table: _Table, index: int) -> Obstacle:
    table.check_keys([f.name for f in dataclasses.fields(Obstacle)])
    box = table.numbers("box", 4)
    if not (box[0] < box[2] and box[1] < box[3]):
        raise table.error("box", f"{table.label('box')} must be [x0, y0, x1, y1] with x0 < x1 "
                                 f"and y0 < y1, got {list(box)!r}")
    return Obstacle(box, table.get("visible", bool, True),  # type: ignore[arg-type]
                    table.get("name", str, f"obstacle {index}"))


def _trigger(table: _Table, place: Any) -> Trigger:
    given = [k for k in TRIGGERS if k in table]
    if len(given) != 1:
        raise table.error(given[1] if len(given) > 1 else None,
                          f"{_name(table.path)} needs exactly one trigger of "
                          f"{', '.join(TRIGGERS)}, got {', '.join(given) or 'none'}")
    key = given[0]
    delay = table.number("delay", 0.0)
    radius = table.number("radius", 1.0, low=0.01)
    if key == "at":
        return Trigger(at=table.number("at"), delay=delay)
    if key == "near":
        value = table.body["near"]
        near = place(table, "near", value) if isinstance(value, str) else table.numbers("near", 2)
        return Trigger(near=near, radius=radius, delay=delay)
    if key == "after_task":
        count = table.get("after_task", int)
        if isinstance(count, bool) or count < 1:
            raise table.error("after_task", f"{table.label('after_task')} must be a task number "
                                            f"from 1, got {count!r}")
        return Trigger(after_task=count, delay=delay)
    recoveries = (ANY_RECOVERY, *sorted(a for a in BEHAVIORS if a != "FP"))
    return Trigger(after_recovery=table.choice("after_recovery", recoveries, None), delay=delay)


def _fault(table: _Table, floor: Floor, obstacles: tuple[Obstacle, ...], place: Any) -> Fault:
    table.check_keys(_FAULT_KEYS)
    kind = table.choice("kind", FAULT_KINDS, None)
    trigger = _trigger(table, place)
    fault = Fault(kind, trigger,
                  factor=table.number("factor", 1.0, high=1.0),
                  heading=table.number("heading", 0.0, low=-360.0, high=360.0),
                  dx=table.number("dx", 0.0, low=-1e3, high=1e3),
                  dy=table.number("dy", 0.0, low=-1e3, high=1e3))
    if kind == "kidnap":
        if ("place" in table) == ("pose" in table):
            raise table.error(None, f"{_name(table.path)}: a kidnap takes the robot to a place "
                                    f"letter (place = 'h') or a position (pose = [x, y]): one")
        if "place" in table:
            to = place(table, "place", table.body["place"])
            fault = dataclasses.replace(fault, place=table.body["place"], to=to)
        else:
            to = table.numbers("pose", 2)
            if floor.is_wall(*to):
                raise table.error("pose", f"{table.label('pose')} {list(to)!r} is in a wall or "
                                          f"off the floor")
            fault = dataclasses.replace(fault, to=to)
    if kind in OBSTACLE_EVENTS:
        names = [o.name for o in obstacles]
        target = table.get("obstacle", str)
        if target not in names:
            raise table.error("obstacle", f"{table.label('obstacle')}: unknown obstacle "
                                          f"{target!r}{did_you_mean(target, names)}; known: "
                                          f"{', '.join(names) or 'none'}")
        fault = dataclasses.replace(fault, obstacle=target)
        if kind == "move":
            fault = dataclasses.replace(fault, by=table.numbers("by", 2),
                                        speed=table.number("speed", 0.0, high=10.0))
    return fault


def _override(default: Any, table: _Table) -> Any:
    """``default`` (a dataclass) with the numbers of the table put in, each checked."""
    table.check_keys([f.name for f in dataclasses.fields(default)])
    changes: dict[str, Any] = {}
    for key, value in table.body.items():
        current = getattr(default, key)
        if isinstance(current, tuple):
            changes[key] = table.numbers(key, len(current))
        elif type(current) is int:
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise table.error(key, f"{table.label(key)} must be a positive integer, got "
                                       f"{value!r}")
            changes[key] = value
        else:
            changes[key] = table.number(key, low=-math.inf)
    return dataclasses.replace(default, **changes)
