"""Helpers shared by the test modules (a plain package: `from tests.helpers.surface import ...`,
run from the repository root as `python -m pytest` does)."""
