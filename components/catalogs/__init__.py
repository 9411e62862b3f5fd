"""FMU catalog entries, one module per scenario family (each defines ``ENTRIES``)."""
