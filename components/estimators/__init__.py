"""Estimators components."""
