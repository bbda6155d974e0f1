"""vigia.sim."""
