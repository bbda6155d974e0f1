"""The models that ship with vigia, parsed from their factored files once.

The texts are the model layer's (:func:`vigia.model.robot.robot_text`,
:func:`vigia.model.generated.generated_text`); parsing them is this layer's.
"""

from __future__ import annotations

from functools import cache

from vigia.formats.factored import parse_factored
from vigia.model.factored import FactoredModel
from vigia.model.generated import generated_text
from vigia.model.pomdp import POMDP
from vigia.model.robot import ROBOT_SOURCE, robot_text


@cache
def robot_factored() -> FactoredModel:
    """The paper's model as a :class:`FactoredModel` (parsed once)."""
    return parse_factored(robot_text(), source=ROBOT_SOURCE)


def robot_model() -> POMDP:
    """The paper's model compiled to the flat POMDP (cached): 128 states, 7 actions, 64 obs."""
    return robot_factored().compile()


@cache
def generated_model(n: int) -> FactoredModel:
    """The generated family's model with ``n`` components, parsed from
    :func:`~vigia.model.generated.generated_text` (once)."""
    return parse_factored(generated_text(n), source=f"generated-{n}.pomdp")
