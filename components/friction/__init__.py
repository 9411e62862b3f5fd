"""Friction components."""
