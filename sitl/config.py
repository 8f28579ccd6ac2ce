"""Everything that configures one simulated vehicle (also what `gcs sitl` parses into)."""

from __future__ import annotations

from dataclasses import dataclass

STORE_MAX_ITEMS = 5000  # what the simulated mission store holds; a larger MISSION_COUNT gets NO_SPACE


@dataclass(frozen=True, kw_only=True)
class SitlConfig:
    listen: str = "tcpin:127.0.0.1:5760"  # tcpin:HOST:PORT or udpin:HOST:PORT; port 0 picks a free one
    sysid: int = 1
    autopilot: str = "ardupilot"  # or "px4"
    home: tuple[float, float, float] = (67.28, 14.40, 0.0)  # lat deg, lon deg, alt m AMSL
    heading_deg: float = 0.0  # where the plane points on the ground (it takes off that way); a
    # world's [home] heading, if it has one, wins, as ArduPlane's --home LAT,LON,ALT,HEADING
    loss: float = 0.0
    duplicate: float = 0.0
    reorder: float = 0.0
    latency_ms: float = 0.0
    bandwidth: float | None = None  # bytes/s each way, None: unlimited
    seed: int = 0
    # "in-place" (ArduPilot: a failed upload leaves the old mission truncated) or "atomic" (PX4
    # writes the other dataman slot); None: as the autopilot does.
    write_mode: str | None = None
    signing_key: str | None = None  # passphrase; the secret is its SHA-256, as in MAVProxy
    world: str | None = None  # scenario TOML: home, obstacles and [radar]
    log: str | None = None  # JSON lines file of true state and events
    speedup: float = 1.0
    boot_no_space_s: float = 1.0
    preload: int = 0  # mission items held at boot (sitl.sample_missions' survey around home); 0: none
    # Drive uploads with MISSION_REQUEST (True) or MISSION_REQUEST_INT (False); None: as the autopilot does.
    legacy_requests: bool | None = None
    # The vehicle's own upload timers; None: the autopilot's (ArduPilot 1 s / 8 s, PX4 0.25 s / 5 s).
    mission_resend_s: float | None = None
    mission_timeout_s: float | None = None

    def __post_init__(self) -> None:
        scheme = self.listen.split(":", 1)[0]
        if scheme not in ("tcpin", "udpin") or self.listen.count(":") != 2:
            raise ValueError(f"listen must look like tcpin:HOST:PORT or udpin:HOST:PORT, not {self.listen!r}")
        port = self.listen.rsplit(":", 1)[1]
        if not port.isdigit() or not 0 <= int(port) <= 65535:
            raise ValueError(f"listen port must be a number from 0 to 65535 (0: any free port), not {port!r}")
        if self.autopilot not in ("ardupilot", "px4"):
            raise ValueError(f"autopilot must be 'ardupilot' or 'px4', not {self.autopilot!r}")
        if self.write_mode is None:
            object.__setattr__(self, "write_mode", "in-place" if self.autopilot == "ardupilot" else "atomic")
        if self.write_mode not in ("in-place", "atomic"):
            raise ValueError(f"write_mode must be 'in-place' or 'atomic', not {self.write_mode!r}")
        if not 1 <= self.sysid <= 255:
            raise ValueError(f"sysid must be between 1 and 255, not {self.sysid}")
        if self.preload != 0 and not 3 <= self.preload <= STORE_MAX_ITEMS:
            raise ValueError(f"preload must be 0 or a mission of 3 to {STORE_MAX_ITEMS} items, "
                             f"not {self.preload}")
        if self.speedup <= 0:
            raise ValueError(f"speedup must be > 0, not {self.speedup}")
        if not 0.0 <= self.heading_deg < 360.0:
            raise ValueError(f"heading_deg must be from 0 to below 360 degrees true, not {self.heading_deg}")
        if len(self.home) != 3 or abs(self.home[0]) > 90 or abs(self.home[1]) > 180:
            raise ValueError(
                f"home must be (lat, lon, alt) with |lat| <= 90 and |lon| <= 180, not {self.home}"
            )
