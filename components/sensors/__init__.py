"""Sensors components."""
