"""The public surface of vigia.sim, pinned."""

from __future__ import annotations

import vigia.sim


def test_public_names() -> None:
    assert sorted(vigia.sim.__all__) == [
        "CommonDraws", "ConstantAction", "Evaluation", "ObservingDecisor", "Omniscient", "Oracle",
        "RoundRobinRecovery", "Row", "RowSampler", "Simulator", "Start", "StepRewards", "evaluate",
        "horizon_for", "robot_baselines", "standard_starts",
    ]
    # ObservingDecisor is the policy interface's (vigia.decision.base), re-exported here.
    for name in set(vigia.sim.__all__) - {"ObservingDecisor"}:
        assert getattr(vigia.sim, name).__module__.startswith("vigia.sim.")
