"""The thesis routes (chapters 4, 5.1, 5.2, 6.3), the autopilot that drives them, their traces.

`drive(route) -> (keyframes, events)` drives a route in the simulation; `write_trace` saves the
tilt as a scripted trace (rig/routes/traces/<route>.yaml, the rig.script format).
"""
from rig.routes.autopilot import RouteFailed, check_drive, drive, drive_world, write_trace
from rig.routes.catalog import ROUTES, Leg, Route

__all__ = ["ROUTES", "Leg", "Route", "RouteFailed", "check_drive", "drive", "drive_world", "write_trace"]
