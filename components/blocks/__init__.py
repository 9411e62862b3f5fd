"""Signal blocks: generic, unit-free building blocks (gains) for wiring and master tests."""
