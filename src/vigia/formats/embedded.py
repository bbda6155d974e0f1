"""The models that ship with vigia, parsed from their factored files once.

The texts are the model layer's (:func:`vigia.model.robot.robot_text`,
:func:`vigia.model.generated.generated_text`); parsing them is this layer's.
"""

from __future__ import annotations

from functools import cache

from vigia.errors import UnknownNameError
from vigia.formats.factored import parse_factored
from vigia.model.factored import FactoredModel
from vigia.model.generated import generated_text
from vigia.model.pomdp import POMDP
from vigia.model.robot import FITTED_SOURCE, ROBOT_SOURCE, robot_text

#: The embedded models by the name ``load_model`` knows them by: the paper's, and the same
#: structure with the numbers fitted to the bench robot's tuning runs.
EMBEDDED = {"robot": ROBOT_SOURCE, "robot-fitted": FITTED_SOURCE}


@cache
def robot_factored(name: str = "robot") -> FactoredModel:
    """The embedded model ``name`` (the paper's by default) as a :class:`FactoredModel`,
    parsed once."""
    if name not in EMBEDDED:
        raise UnknownNameError("embedded model", name, EMBEDDED)
    return parse_factored(robot_text(EMBEDDED[name]), source=EMBEDDED[name])


def robot_model(name: str = "robot") -> POMDP:
    """The embedded model ``name`` (the paper's by default) compiled to the flat POMDP (cached):
    128 states, 7 actions, 64 observations."""
    return robot_factored(name).compile()


@cache
def generated_model(n: int) -> FactoredModel:
    """The generated family's model with ``n`` components, parsed from
    :func:`~vigia.model.generated.generated_text` (once)."""
    return parse_factored(generated_text(n), source=f"generated-{n}.pomdp")
