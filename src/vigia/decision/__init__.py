"""vigia.decision."""
