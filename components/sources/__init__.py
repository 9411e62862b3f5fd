"""Sources components."""
