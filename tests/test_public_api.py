"""The public surface of vigia, pinned: a name added or removed here is an API change."""

import importlib
import inspect
import re
from pathlib import Path

import pytest

SURFACE = {
    "vigia": [
        "POMDP", "ConfigError", "ImpossibleObservationError", "MemoryBudgetError", "ModelError",
        "ParseError", "RewardRules", "UnknownNameError", "VigiaError", "__version__",
        "check_consistency", "consistency_problems", "load_model",
    ],
    "vigia.model": [
        "POMDP", "ROW_TOLERANCE", "WILDCARD", "Matrix", "RewardRules", "Storage",
        "check_consistency", "choose_storage", "consistency_problems",
    ],
    "vigia.formats": ["EMBEDDED", "load_factored", "load_model"],
    "vigia.belief": [
        "BeliefUpdater", "ImpossibleObservationWarning", "OnImpossible", "as_beliefs",
        "describe_belief", "kronecker_factors",
    ],
    "vigia.solvers": ["SOLVERS", "MDPConvergenceWarning", "MDPSolution", "PointBasedResult",
                      "solve", "value_iteration"],
    "vigia.decision": [
        "DECISORS", "STRATEGIES", "TIE_TOLERANCE", "AlphaVectorPolicy", "BeliefWeightedScore",
        "Decision", "Decisor", "DualMode", "MostLikelyState", "ObservingDecisor", "action_voting",
        "first_best", "make_decisor", "policy_votes", "qmdp", "solved_decisor",
    ],
    "vigia.bench": [
        "BenchAdapter", "BenchRun", "BenchWorld", "NAVIGATORS", "Scenario", "load_scenario",
        "make_navigator", "run_scenario", "scenario_names",
    ],
    "vigia.plots": ["PALETTE", "new_figure", "save_figure"],
    "vigia.testing": ["CheckFailed", "check_adapter", "check_decisor", "check_model",
                      "check_monitor", "check_solver"],
    "vigia.extras": ["EXTRAS", "MissingExtraError", "require"],
    "vigia.core.registry": ["Registry"],
    "vigia.supervisor.step": ["StepResult", "step"],
    "vigia.core.telemetry": ["NUMERIC_FIELDS", "ActionOutcome", "ReportsStack", "StackReport",
                             "Telemetry", "path_length"],
    "vigia.core.symptoms": ["Symptom"],
    "vigia.core.decision": ["TIE_TOLERANCE", "Decision", "first_best"],
    "vigia.core.alpha": ["AlphaVectors"],
    "vigia.core.config": ["DEFAULT_CONFIG", "SECTIONS", "check_keys", "in_range", "parse_toml",
                          "read_config"],
}


@pytest.mark.parametrize("module_name", sorted(SURFACE))
def test_public_surface_is_pinned(module_name):
    module = importlib.import_module(module_name)
    assert sorted(module.__all__) == sorted(SURFACE[module_name])
    missing = [name for name in module.__all__ if not hasattr(module, name)]
    assert not missing


def test_every_error_is_a_vigia_error():
    import vigia

    for name in ("ConfigError", "ImpossibleObservationError", "MemoryBudgetError", "ModelError",
                 "ParseError", "UnknownNameError"):
        assert issubclass(getattr(vigia, name), vigia.VigiaError)


DOCS = [Path(__file__).resolve().parents[1] / "README.md",
        *sorted((Path(__file__).resolve().parents[1] / "docs").glob("*.md"))]
#: Entry-point groups the docs name (not modules).
GROUPS = {"vigia.monitors", "vigia.decisors", "vigia.solvers"}


def resolve(dotted: str) -> object:
    """The module or attribute ``dotted`` names (``vigia.solvers.solve``)."""
    parts = dotted.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            found: object = importlib.import_module(".".join(parts[:cut]))
        except ModuleNotFoundError:
            continue
        for name in parts[cut:]:
            found = getattr(found, name)
        return found
    raise ModuleNotFoundError(dotted)


def test_what_the_docs_tell_users_to_import_is_public():
    """Every ``from vigia... import ...`` and every `vigia.x.y` the docs show exists, through
    public (not underscored) modules, and what is imported from a package is in its ``__all__``."""
    problems = []
    for doc in DOCS:
        text = doc.read_text(encoding="utf-8")
        for module, names in re.findall(r"^\s*from (vigia[\w.]*) import ([\w, ]+)$", text, re.M):
            if any(part.startswith("_") for part in module.split(".")):
                problems.append(f"{doc.name}: imports from the private module {module}")
                continue
            found = importlib.import_module(module)
            public = getattr(found, "__all__", None)
            for name in (n.strip() for n in names.split(",")):
                if not hasattr(found, name):
                    problems.append(f"{doc.name}: {module} has no {name}")
                elif public is not None and name not in public and \
                        not inspect.ismodule(getattr(found, name)):
                    problems.append(f"{doc.name}: {name} is not in {module}.__all__")
        for dotted in set(re.findall(r"`(vigia(?:\.\w+)+)", text)) - GROUPS:
            # a private module on the way is an import the docs should not teach; a private
            # name at the end may be cited for its value (robustness.md cites limits)
            if any(part.startswith("_") for part in dotted.split(".")[:-1]):
                problems.append(f"{doc.name}: names the private module in {dotted}")
                continue
            try:
                resolve(dotted)
            except (ImportError, AttributeError) as error:
                problems.append(f"{doc.name}: `{dotted}` does not resolve ({error})")
    assert problems == []
