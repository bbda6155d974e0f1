"""The layering of vigia, pinned: every import points down, none hides in a function, no circle.

``LAYERS`` is the one list of vigia's layers, lowest first (docs/architecture.md explains it). A
module may import its own package and the packages of lower layers, never one of its own layer
or above: a new back-arrow fails here, at the line that makes it. Imports under
``TYPE_CHECKING`` count too (a type is a dependency). An import of vigia inside a function is
allowed only in the command line and the fuzz harness (``LOADS_LATE``: they load each command's
or target's layers when it runs), for the
packages that need an extra (``NEEDS_EXTRA``: a module that uses one only sometimes imports
without it) and in the session-only shims of ``SHIMS``.
"""

from __future__ import annotations

import ast
from functools import cache
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "vigia"

#: vigia's layers, lowest first; packages of one layer do not import each other.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("errors",),
    ("core", "extras"),
    ("model", "monitors"),
    ("formats",),
    ("belief",),
    ("solvers",),
    ("decision",),
    ("supervisor",),
    ("sim", "explain"),
    ("ros", "bench"),
    ("learn", "sweep"),
    ("plots",),
    ("ros2",),
    ("testing", "fuzz"),
    ("cli",),
)
#: Old import paths kept for this session by a module ``__getattr__`` that imports upward.
#: Remove them (and this list) once every branch imports the new paths.
SHIMS = {("vigia.model.robot", "vigia.formats.embedded"),
         ("vigia.model.generated", "vigia.formats.embedded")}
#: The top-level tools that load each target's layers when it runs (a command, a fuzz target).
LOADS_LATE = frozenset({"cli", "fuzz"})
#: The packages that import an optional extra (vigia.extras): lower code may load them late.
NEEDS_EXTRA = frozenset({"bench", "ros", "ros2", "plots"})
LEVEL = {package: level for level, packages in enumerate(LAYERS) for package in packages}


def module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports(path: Path) -> list[tuple[str, int, bool]]:
    """The vigia modules ``path`` imports: (module, line, inside a function)."""
    found = []

    def visit(node: ast.AST, in_function: bool) -> None:
        for child in ast.iter_child_nodes(node):
            inside = in_function or isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef)
            if isinstance(child, ast.ImportFrom) and child.level == 0 and child.module \
                    and child.module.split(".")[0] == "vigia":
                found.append((child.module, child.lineno, inside))
            elif isinstance(child, ast.Import):
                found.extend((a.name, child.lineno, inside) for a in child.names
                             if a.name.split(".")[0] == "vigia")
            visit(child, inside)

    visit(ast.parse(path.read_text(encoding="utf-8")), False)
    return found


def package(module: str) -> str:
    """The layer package of a module (``""`` for the root package ``vigia``)."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


@cache
def _graph() -> dict[str, tuple[tuple[str, int, bool], ...]]:
    return {module_name(p): tuple(imports(p)) for p in sorted(SRC.rglob("*.py"))}


def graph() -> dict[str, list[tuple[str, int, bool]]]:
    """Every module's vigia imports (a fresh copy: tests add edges to it)."""
    return {m: list(found) for m, found in _graph().items()}


def back_arrows(edges: dict[str, list[tuple[str, int, bool]]]) -> list[str]:
    """Every import that points sideways or up, or hides in a function, as ``file:line: why``."""
    problems = []
    for module, found in edges.items():
        here = package(module)
        for target, line, inside in found:
            there = package(target)
            where = f"{module}:{line}: imports {target}"
            if (module, target) in SHIMS:
                continue
            if inside and here not in LOADS_LATE and there not in NEEDS_EXTRA:
                problems.append(f"{where} inside a function (import it at the top; a cycle "
                                "that forces this is a layering problem)")
            if here == "" or here == there:
                continue
            if here not in LEVEL or there not in LEVEL:
                problems.append(f"{where}: add {here or there!r} to LAYERS")
            elif LEVEL[there] >= LEVEL[here]:
                problems.append(f"{where}, but {there} is not below {here} in LAYERS")
    return problems


def cycles(edges: dict[str, list[tuple[str, int, bool]]]) -> list[list[str]]:
    """Import circles between modules (a package's ``__init__`` is the package's module, so a
    submodule importing its own package while the package imports it is a circle)."""
    targets = {m: {t for t, _, _ in found if t in edges and (m, t) not in SHIMS}
               for m, found in edges.items()}
    found, state = [], dict.fromkeys(edges, 0)

    def walk(node: str, path: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(targets[node]):
            if state[nxt] == 1:
                found.append([*path[path.index(nxt):], nxt])
            elif state[nxt] == 0:
                walk(nxt, [*path, nxt])
        state[node] = 2

    for node in sorted(edges):
        if state[node] == 0:
            walk(node, [node])
    return found


def test_every_package_is_in_a_layer():
    packages = {p.name for p in SRC.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    modules = {p.stem for p in SRC.glob("*.py") if p.stem != "__init__"}
    assert sorted((packages | modules) - set(LEVEL) - {"data"}) == []


def test_no_back_arrow_and_no_import_in_a_function():
    assert back_arrows(graph()) == []


def test_no_import_circle():
    assert cycles(graph()) == []


@pytest.mark.parametrize(("module", "target", "inside", "why"), [
    ("vigia.monitors.eps", "vigia.supervisor.telemetry", False, "not below monitors"),
    ("vigia.solvers.mdp", "vigia.decision.base", False, "not below solvers"),
    ("vigia.model.robot", "vigia.formats.factored", True, "inside a function"),
    ("vigia.model.pomdp", "vigia.monitors", False, "not below model"),
])
def test_a_new_back_arrow_is_caught(module, target, inside, why):
    edges = graph()
    edges[module] = [*edges[module], (target, 1, inside)]
    assert any(p.startswith(f"{module}:1: imports {target}") and why in p
               for p in back_arrows(edges))


def test_a_new_circle_is_caught():
    edges = graph()
    edges["vigia.model.rewards"] = [*edges["vigia.model.rewards"], ("vigia.model.pomdp", 1, False)]
    assert ["vigia.model.pomdp", "vigia.model.rewards", "vigia.model.pomdp"] in cycles(edges)
