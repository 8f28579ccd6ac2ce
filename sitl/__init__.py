"""The simulated MAVLink autopilot (a separate program from gcs/: it shares none of its code)."""

from sitl.config import SitlConfig
from sitl.sim import Sitl

__all__ = ["Sitl", "SitlConfig"]
