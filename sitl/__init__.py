"""The simulated MAVLink autopilot (a separate program from gcs/: it shares none of its code)."""

from sitl.config import SitlConfig
from sitl.sim import Sitl, SitlCrashed

__all__ = ["Sitl", "SitlConfig", "SitlCrashed"]
