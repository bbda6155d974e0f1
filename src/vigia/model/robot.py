"""The paper's robot supervision model, compiled from the embedded factored file.

``src/vigia/data/robot.pomdp`` states it in vigia's factored language, every number commented
with its reason; :func:`robot_model` is the flat 128 x 7 x 64 POMDP every part of vigia uses.
"""

from __future__ import annotations

from functools import cache
from importlib.resources import files

from vigia.model.factored import FactoredModel
from vigia.model.pomdp import POMDP

#: The embedded file, as ``load_model`` and ``vigia model show`` name it.
ROBOT_SOURCE = "robot.pomdp"


def robot_text() -> str:
    """The text of the embedded factored file."""
    return files("vigia.data").joinpath(ROBOT_SOURCE).read_text(encoding="utf-8")


@cache
def robot_factored() -> FactoredModel:
    """The paper's model as a :class:`FactoredModel` (parsed once)."""
    from vigia.formats.factored import parse_factored

    return parse_factored(robot_text(), source=ROBOT_SOURCE)


def robot_model() -> POMDP:
    """The paper's model compiled to the flat POMDP (cached): 128 states, 7 actions, 64 obs."""
    return robot_factored().compile()
