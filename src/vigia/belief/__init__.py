"""vigia.belief."""
