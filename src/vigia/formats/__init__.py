"""vigia.formats."""
