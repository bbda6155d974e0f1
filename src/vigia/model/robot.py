"""The paper's robot supervision model, compiled from the embedded factored file.

``src/vigia/data/robot.pomdp`` states it in vigia's factored language, every number commented
with its reason; :func:`vigia.formats.embedded.robot_model` is the flat 128 x 7 x 64 POMDP every
part of vigia uses.
"""

from __future__ import annotations

from importlib.resources import files
from typing import Any

#: The embedded file, as ``load_model`` and ``vigia model show`` name it.
ROBOT_SOURCE = "robot.pomdp"
#: The same structure with the numbers ``vigia learn`` fitted to the bench robot's tuning runs
#: (written by ``benchmarks/bench_learn_nav.py --model-out``; docs/learning.md).
FITTED_SOURCE = "robot-fitted.pomdp"


def robot_text(source: str = ROBOT_SOURCE) -> str:
    """The text of an embedded factored file (the paper's model by default)."""
    return files("vigia.data").joinpath(source).read_text(encoding="utf-8")


def __getattr__(name: str) -> Any:
    """``robot_factored`` and ``robot_model`` moved to :mod:`vigia.formats.embedded` (parsing is
    the formats layer's); this session-only shim keeps the old path. Remove after the session."""
    if name in ("robot_factored", "robot_model"):
        import vigia.formats.embedded as embedded  # the shim's allowed back-arrow

        return getattr(embedded, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
