"""Writing the files the formats make (reading goes through each format's reader)."""

from __future__ import annotations

from pathlib import Path

from vigia.errors import VigiaError


def write_text(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` (UTF-8); a path that cannot be written is a VigiaError."""
    try:
        Path(path).write_text(text, encoding="utf-8")
    except OSError as error:
        raise VigiaError(f"{path}: cannot write it: {error.strerror or error}") from None
