"""Scenario files bundled with the package (the demo's world)."""
