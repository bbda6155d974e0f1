"""vigia.solvers."""
