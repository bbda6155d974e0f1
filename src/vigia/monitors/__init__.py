"""vigia.monitors."""
