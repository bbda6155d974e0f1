"""Model files: Cassandra's .POMDP format and vigia's factored superset of it.

:func:`load_model` is the one entry point commands use: a path to a plain or factored file, or the
name of an embedded model (``robot``, the paper's model, is the default). A file is told factored
or plain by its content (:func:`vigia.formats.factored.is_factored`), never by its name.
"""

from __future__ import annotations

from pathlib import Path

from vigia.errors import VigiaError
from vigia.model import POMDP


def load_model(spec: str | Path | None = None) -> POMDP:
    """The model ``spec`` names: ``None`` or ``"robot"`` (the embedded robot model), or a file."""
    if spec is None or str(spec) == "robot":
        from vigia.model.robot import robot_model

        return robot_model()
    from vigia.formats.factored import is_factored, parse_factored

    path = Path(spec)
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as error:
        raise VigiaError(f"cannot read the model {path}: {error.strerror or error}; give a "
                         "file path or 'robot' for the embedded model") from None
    if is_factored(text):
        return parse_factored(text, source=str(path)).compile()
    from vigia.formats.cassandra import read_pomdp

    return read_pomdp(path)
