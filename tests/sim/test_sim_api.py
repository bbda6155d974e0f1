"""The public surface of vigia.sim, pinned."""

from __future__ import annotations

import vigia.sim


def test_public_names() -> None:
    assert sorted(vigia.sim.__all__) == [
        "CommonDraws", "ConstantAction", "Evaluation", "ObservingDecisor", "RoundRobinRecovery",
        "Row", "RowSampler", "Simulator", "Start", "StepRewards", "evaluate", "horizon_for",
        "robot_baselines", "standard_starts",
    ]
    for name in vigia.sim.__all__:
        assert getattr(vigia.sim, name).__module__.startswith("vigia.sim.")
