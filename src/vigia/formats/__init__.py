"""Model files: Cassandra's .POMDP format and vigia's factored superset of it.

:func:`load_model` is the one entry point commands use: a path to a plain or factored file, or the
name of an embedded model (``robot``, the paper's model, is the default; ``robot-fitted`` is its
structure with the numbers fitted to the bench robot's tuning runs). A file is told factored
or plain by its content (:func:`vigia.formats.factored.is_factored`), never by its name.
"""

from __future__ import annotations

from pathlib import Path

from vigia.core.io import read_text
from vigia.formats._files import write_text as write_text  # its old path, kept
from vigia.formats.cassandra import read_pomdp
from vigia.formats.embedded import EMBEDDED, robot_factored
from vigia.formats.factored import is_factored, parse_factored
from vigia.model import POMDP
from vigia.model.factored import FactoredModel

__all__ = ["EMBEDDED", "load_factored", "load_model"]


def load_factored(spec: str | Path | None = None) -> FactoredModel | None:
    """The factored model ``spec`` names (as :func:`load_model`), or ``None`` for a plain file."""
    if spec is None or str(spec) in EMBEDDED:
        return robot_factored(str(spec or "robot"))
    path = Path(spec)
    text = read_text(path, what="model", hint="give a model file or an embedded model "
                     f"({', '.join(EMBEDDED)})", decode_hint="is this a model file?")
    return parse_factored(text, source=str(path)) if is_factored(text) else None


def load_model(spec: str | Path | None = None) -> POMDP:
    """The model ``spec`` names: ``None`` or ``"robot"`` (the embedded robot model), another
    embedded model's name (:data:`EMBEDDED`), or a file."""
    factored = load_factored(spec)
    if factored is not None:
        return factored.compile()
    return read_pomdp(Path(spec))  # type: ignore[arg-type]

