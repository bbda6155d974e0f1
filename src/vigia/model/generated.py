"""A generated family of robot models: the paper's seven components and more exceptions.

Use it to size inference and solvers past the flat model (``vigia model generate N``,
``benchmarks/bench_factored.py``). Model ``n`` is the robot's factored file with ``n - 7``
exceptions added, cycling through six kinds a team would add (a low battery, a closed door, wheel
slip, an elevator out of service, a crowd, lost Wi-Fi), numbered ``BAT1``, ``DOOR2``, .... Each
has its own monitor (``mBAT1``, ...), observable during FP: a noisy-OR with a leak, fired by its
exception and, more weakly, by the exception before it (a closed door also slows the robot as a
crowd does), so symptoms have two or three parents. Every third exception arises more often
given the one before it (a transition ``given``), the batteries are three-valued (ok, low,
empty), and each exception is fixed by one of the paper's actions, so the bench's adapter runs
every model of the family. The robot's own monitors are unchanged: on the bench the extra
exceptions never fire.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from vigia.errors import ConfigError
from vigia.model.robot import robot_text

#: The sizes the issue asks for (``n`` components in all).
FAMILY = (7, 10, 14, 18, 22, 32, 64)
#: The paper's components, before the added ones.
BASE = 7


@dataclass(frozen=True)
class _Kind:
    """One kind of added exception: how it comes and goes, what fixes it, what shows it."""

    prefix: str
    what: str
    arise: float  # per FP step
    clear: float  # per FP step, by itself
    fix: str  # the action that fixes it
    fixed: float  # and how often
    leak: float  # its monitor's false alarms per step
    shows: float  # P(monitor fires | exception)
    cost: float  # per FP step driven with it


KINDS = (
    _Kind("BAT", "battery low", 0.002, 0.0, "SH", 0.95, 0.01, 0.9, -3.0),
    _Kind("DOOR", "a door on the route closed", 0.005, 0.05, "NP", 0.9, 0.02, 0.7, -2.0),
    _Kind("SLIP", "a wheel slips", 0.004, 0.1, "MA", 0.8, 0.03, 0.6, -2.0),
    _Kind("ELEV", "the elevator out of service", 0.002, 0.02, "NP", 0.6, 0.01, 0.8, -2.0),
    _Kind("CROWD", "a crowd in the corridor", 0.01, 0.2, "GO", 0.5, 0.05, 0.6, -1.0),
    _Kind("WIFI", "Wi-Fi lost", 0.005, 0.1, "MA", 0.6, 0.02, 0.9, -1.0),
)


def generated_text(n: int) -> str:
    """The factored file of the family's model with ``n`` components (``n >= 7``)."""
    if n < BASE:
        raise ConfigError(f"a generated robot model has at least {BASE} components (the "
                          f"paper's), not {n}")
    base = robot_text()
    anchor = "observable: FP : EPS EPM LD SD"
    if anchor not in base:
        raise ConfigError(f"the robot's file no longer has the line {anchor!r} the generated "
                          "family extends")
    names, decl, rules = [], [], []
    for i in range(1, n - BASE + 1):
        kind = KINDS[(i - 1) % len(KINDS)]
        name = f"{kind.prefix}{i}"
        names.append(name)
        rules.append(f"\n# {name}: {kind.what}")
        if kind.prefix == "BAT":  # three-valued: ok, low, empty
            decl.append(f"component: {name} : ok low empty")
            a = kind.arise
            rules.append(f"transition: {name} : FP : {1 - a} {a} 0  0 {1 - a} {a}  0 0 1")
            rules.append(f"transition: {name} : {kind.fix} : to {kind.fixed} "
                         f"{1 - kind.fixed} 0")
            cause = f"{name}=low {kind.shows} {name}=empty 0.99"
            fault = f"{name}!=ok"
        else:
            decl.append(f"components: {name}")
            rules.append(f"transition: {name} : FP : arise {kind.arise} clear {kind.clear}")
            rules.append(f"transition: {name} : {kind.fix} : clear {kind.fixed}")
            cause = f"{name} {kind.shows}"
            fault = name
        if i % 3 == 0 and i > 1:  # it comes more often with the exception before it
            before = names[-2]
            cond = f"{before}!=ok" if before.startswith("BAT") else before
            rules.append(f"transition: {name} : FP given {cond} : arise {10 * kind.arise} "
                         f"clear {kind.clear}")
        if i > 1:  # the monitor also fires, weakly, for the exception before it
            before = names[-2]
            cause += f" {before}!=ok 0.2" if before.startswith("BAT") else f" {before} 0.2"
        decl.append(f"observation-components: m{name}")
        rules.append(f"observation: m{name} : FP : noisy-or leak {kind.leak} {cause}")
        rules.append(f"reward: FP from {fault} : {kind.cost}")
    monitors = " ".join(f"m{name}" for name in names)
    head = "\n".join([f"# generated: {n - BASE} exceptions added to the paper's {BASE}",
                      *decl, f"{anchor} {monitors}".rstrip()])
    return base.replace(anchor, head, 1) + "\n".join(rules) + "\n"


def __getattr__(name: str) -> Any:
    """``generated_model`` moved to :mod:`vigia.formats.embedded` (parsing is the formats
    layer's); this session-only shim keeps the old path. Remove after the session."""
    if name == "generated_model":
        import vigia.formats.embedded as embedded  # the shim's allowed back-arrow

        return embedded.generated_model
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
