"""Limits: constraints every step must respect."""
