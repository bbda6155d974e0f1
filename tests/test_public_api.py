"""The public surface of vigia, pinned: a name added or removed here is an API change."""

import importlib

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
        "STRATEGIES", "TIE_TOLERANCE", "AlphaVectorPolicy", "BeliefWeightedScore", "Decision",
        "Decisor", "DualMode", "MostLikelyState", "ObservingDecisor", "action_voting",
        "first_best", "make_decisor", "policy_votes", "qmdp", "solved_decisor",
    ],
    "vigia.bench": [
        "BenchAdapter", "BenchRun", "BenchWorld", "NAVIGATORS", "Scenario", "load_scenario",
        "make_navigator", "run_scenario", "scenario_names",
    ],
    "vigia.plots": ["PALETTE", "new_figure", "save_figure"],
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
