"""Plants components."""
