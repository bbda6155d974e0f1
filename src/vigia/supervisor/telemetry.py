"""Moved to :mod:`vigia.core.telemetry` (the bottom layer); this path re-exports it."""

from vigia.core.telemetry import NUMERIC_FIELDS, ActionOutcome, Telemetry, path_length

__all__ = ["NUMERIC_FIELDS", "ActionOutcome", "Telemetry", "path_length"]
