"""vigia.plots."""
