"""Reduced components."""
