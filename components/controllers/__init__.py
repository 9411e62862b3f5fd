"""Controllers components."""
