"""Component kernels and their FMU adapters (see ``docs/components.md`` for the contracts)."""
