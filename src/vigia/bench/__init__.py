"""vigia.bench."""
