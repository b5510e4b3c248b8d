"""Pytest configuration shared by the suite."""
