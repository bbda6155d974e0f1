"""Model files: Cassandra's .POMDP format and vigia's factored superset of it.

:func:`load_model` is the one entry point commands use: a path to a plain or factored file, or the
name of an embedded model (``robot``, the paper's model, is the default).
"""

from __future__ import annotations

from pathlib import Path

from vigia.model import POMDP


def load_model(spec: str | Path | None = None) -> POMDP:
    """The model ``spec`` names: ``None`` or ``"robot"`` (the embedded robot model), or a file."""
    if spec is None or str(spec) == "robot":
        from vigia.model.robot import robot_model

        return robot_model()
    from vigia.formats.cassandra import read_pomdp

    return read_pomdp(Path(spec))
