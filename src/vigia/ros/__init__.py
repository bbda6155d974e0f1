"""vigia.ros."""
