"""vigia.supervisor."""
