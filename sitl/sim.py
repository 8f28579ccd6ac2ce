"""`Sitl`: one simulated vehicle served over real sockets from a background thread.

Two clocks: the link clock is wall time (radio latency, transfer timeouts), simulated time runs
`speedup` times faster (flight, telemetry rates, the log's "t"). One thread runs the loop; the
public methods take the same lock, so tests can inspect the true state at any moment.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

from missions.items import MISSION_TYPE_MISSION, RawItem
from sitl.autopilot import BROADCAST, Autopilot, Identity, home_item
from sitl.config import SitlConfig
from sitl.faults import Faults
from sitl.log import JsonLog
from sitl.mission_server import ARDUPILOT_TIMING, PX4_TIMING, MissionServer, Peer, ProtocolTiming
from sitl.sample_missions import survey_mission
from sitl.signing import secret_from_passphrase
from sitl.transport import Connection, Transport
from sitl.vehicle import MISSION_ACTIVE, Vehicle

LOOP_PERIOD_S = 0.01
STATE_LOG_PERIOD_S = 1.0  # simulated seconds

_logger = logging.getLogger("sitl")


class SitlCrashed(RuntimeError):
    """The simulator's loop died of an exception (the cause is chained); the vehicle went silent then."""


def _timing(config: SitlConfig) -> ProtocolTiming | None:
    if config.mission_resend_s is None and config.mission_timeout_s is None:
        return None
    base = ARDUPILOT_TIMING if config.autopilot == "ardupilot" else PX4_TIMING
    return replace(
        base,
        request_resend_s=config.mission_resend_s or base.request_resend_s,
        upload_timeout_s=config.mission_timeout_s or base.upload_timeout_s,
    )


class Sitl:
    """Use as a context manager: listening on return from __enter__, stopped on exit."""

    def __init__(self, config: SitlConfig) -> None:
        self.config = config
        self._lock = threading.RLock()
        self._events: list[dict[str, Any]] = []
        self._events_changed = threading.Condition()
        self._stop = threading.Event()
        self._stopped = False
        self._thread: threading.Thread | None = None
        self.error: Exception | None = None  # what killed the loop, if anything did
        self._faults = Faults(
            loss=config.loss,
            duplicate=config.duplicate,
            reorder=config.reorder,
            latency_ms=config.latency_ms,
            bandwidth=config.bandwidth,
        )
        self._secret = secret_from_passphrase(config.signing_key) if config.signing_key else None
        self._all_connections: list[Connection] = []
        self._inside: set[int] = set()
        self._radar = None
        if config.world:
            from sitl.radar import Radar  # only worlds need the scenario parser

            self._radar = Radar.from_file(config.world, seed=config.seed)
        home = self._radar.home if self._radar and self._radar.home else config.home
        self.home = home
        self._log = JsonLog(config.log) if config.log else None
        self._wall0 = time.monotonic()
        self._sim_s = 0.0
        self._last_wall = self._wall0
        self._next_state_log = 0.0
        self._link_down_until = float("-inf")
        ardupilot = config.autopilot == "ardupilot"
        self.missions = MissionServer(
            autopilot=config.autopilot,
            write_mode=config.write_mode,
            home=lambda: home_item(home),
            clock=time.monotonic,
            legacy_requests=config.legacy_requests,
            timing=_timing(config),
            boot_no_space_s=config.boot_no_space_s,
            current_seq=lambda: self.vehicle.state.current_seq,
            on_change=self._mission_changed,
            mission_running=lambda: (
                self.vehicle.state.mode == "AUTO" and self.vehicle.state.mission_state == MISSION_ACTIVE
            ),
        )
        if config.preload:
            self.missions.preload(survey_mission(config.preload, lat=home[0], lon=home[1]))
        self.vehicle = Vehicle(
            home=home,
            mission=lambda: self.missions.stored(MISSION_TYPE_MISSION),
            first_item=1 if ardupilot else 0,
            end_in_rtl=ardupilot,
        )
        heading = self._radar.heading_deg if self._radar and self._radar.heading_deg is not None \
            else config.heading_deg
        r = math.radians(heading)
        self.vehicle.state.heading = math.atan2(math.sin(r), math.cos(r))  # -pi..pi, as it flies
        self.autopilot = Autopilot(
            Identity(sysid=config.sysid, autopilot=config.autopilot),
            self.vehicle,
            self.missions,
            reboot=self.reboot,
        )
        self.transport = Transport(config.listen, self._make_connection)

    # ----- life cycle -----
    def __enter__(self) -> Sitl:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def start(self) -> None:
        self._event("boot", autopilot=self.config.autopilot, listen=self.connect_url)
        self._thread = threading.Thread(target=self._run, name="sitl", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        if self._stopped:
            return
        self._stopped = True
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
        with self._lock:
            self.transport.close()
        # What the link really did, for whoever reads the log afterwards (e.g. that loss happened).
        stats = self.link_stats()
        self._event("link_stats", links=stats, lost=sum(c["in_lost"] + c["out_lost"] for c in stats),
                    sent=sum(c["in_sent"] + c["out_sent"] for c in stats))
        with self._lock:
            if self._log:
                self._log.close()
        if self.error is not None:
            raise SitlCrashed(f"The simulated vehicle's loop died: {self.error!r}") from self.error

    @property
    def connect_url(self) -> str:
        """What a client passes to pymavlink: tcp:HOST:PORT, or udpout:HOST:PORT for a udpin listener."""
        return self.transport.connect_url

    # ----- control and inspection -----
    def mission(self, mission_type: int = MISSION_TYPE_MISSION) -> list[RawItem]:
        """The stored list exactly as a download would return it (a copy)."""
        with self._lock:
            return self.missions.items(mission_type, flag_current=False)

    def state(self) -> dict[str, Any]:
        """The true vehicle state."""
        with self._lock:
            return self._state_record()

    def drop_link(self, seconds: float) -> None:
        """Nothing in or out on any connection for `seconds` (wall time); sockets stay open."""
        with self._lock:
            now = time.monotonic()
            self._link_down_until = now + seconds
            for conn in self.transport.connections.values():
                conn.cut(now, seconds)
            self._event("link_drop", seconds=seconds)

    def reboot(self) -> None:
        """Stored missions survive; transfers are lost and the NO_SPACE window starts again."""
        with self._lock:
            self.missions.reboot()
            self._event("reboot")

    def set_faults(self, **changes: float | None) -> None:
        with self._lock:
            self._faults = replace(self._faults, **changes)
            for conn in self.transport.connections.values():
                conn.set_faults(self._faults)
            self._event("faults", **{k: v for k, v in changes.items()})

    def link_stats(self) -> list[dict[str, int]]:
        """Per connection ever made: packets sent into and lost by each direction's faulty pipe."""
        with self._lock:
            return [
                {
                    "link": c.link_id,
                    "in_sent": c.inbound.sent,
                    "in_lost": c.inbound.lost,
                    "out_sent": c.outbound.sent,
                    "out_lost": c.outbound.lost,
                }
                for c in self._all_connections
            ]

    def rejected_packets(self) -> int:
        """Packets refused by any connection's parser so far (bad CRC or signature)."""
        with self._lock:
            return sum(c.rejected for c in self._all_connections)

    # ----- internals -----
    def _make_connection(self, link: int, write: Any) -> Connection:
        conn = Connection(link, write, self.config.sysid, 1, self._faults, self.config.seed, self._secret)
        now = time.monotonic()
        if now < self._link_down_until:
            conn.cut(now, self._link_down_until - now)
        self._all_connections.append(conn)
        # A first HEARTBEAT right away spares every client up to a second of waiting for discovery.
        conn.send(self.autopilot.heartbeat(), now)
        self._event("client_connected", link=link)
        return conn

    def _mission_changed(self, mission_type: int) -> None:
        self.vehicle.mission_changed()
        if not self.missions.receiving(mission_type):
            self._event("mission_stored", mission_type=mission_type, count=self.missions.count(mission_type))

    def _event(self, name: str, **data: Any) -> None:
        record = {"t": round(self._sim_s, 3), "type": "event", "event": name, **data}
        if self._log:
            self._log.write(record)
        with self._events_changed:
            self._events.append(record)
            self._events_changed.notify_all()

    def events(self, name: str | None = None) -> list[dict[str, Any]]:
        """Every event so far (as written to the log), optionally only those called `name`."""
        with self._events_changed:
            return [e for e in self._events if name is None or e["event"] == name]

    def wait_event(
        self, name: str, timeout: float, where: Callable[[dict], bool] = lambda e: True, after: int = 0
    ) -> dict[str, Any] | None:
        """Block until an event `name` (matching `where`, at index >= after) happens; None on timeout."""
        deadline = time.monotonic() + timeout
        with self._events_changed:
            while True:
                for record in self._events[after:]:
                    if record["event"] == name and where(record):
                        return record
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return None
                self._events_changed.wait(remaining)

    def _state_record(self) -> dict[str, Any]:
        s = self.vehicle.state
        lat, lon, alt = self.vehicle.position()
        return {
            "t": round(self._sim_s, 3),
            "type": "state",
            "lat": lat,
            "lon": lon,
            "alt": round(alt, 3),
            "x": round(s.x, 3),
            "y": round(s.y, 3),
            "mode": s.mode,
            "armed": s.armed,
            "current_seq": s.current_seq,
            "mission_state": s.mission_state,
            "airspeed": round(s.airspeed, 3),
            "heading_deg": round(math.degrees(s.heading) % 360, 2),
            "on_ground": s.on_ground,
        }

    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                with self._lock:
                    timeout = self._timeout()
                ready = self.transport.wait(timeout)  # the only step outside the lock
                with self._lock:
                    now = time.monotonic()
                    self.transport.handle(ready, now)
                    self._iterate(now)
        except Exception as exc:  # a daemon thread dies silently: record it for stop() to raise
            self._crashed(exc)

    def _crashed(self, exc: Exception) -> None:
        self.error = exc
        _logger.error("The simulated vehicle's loop died; closing its connections.", exc_info=exc)
        with self._lock:
            self._event("crash", error=repr(exc))
            # Closed sockets tell every client at once, instead of a vehicle that merely went quiet.
            self.transport.close()

    def _timeout(self) -> float:
        now = time.monotonic()
        due = [c.next_due() for c in self.transport.connections.values()]
        due.append(self.missions.next_deadline())
        soonest = min((t for t in due if t is not None), default=now + LOOP_PERIOD_S)
        return max(0.0, min(LOOP_PERIOD_S, soonest - now))

    def _iterate(self, now: float) -> None:
        for link, conn in list(self.transport.connections.items()):
            for msg in conn.messages(now):
                peer = Peer(link, msg.get_srcSystem(), msg.get_srcComponent())
                if msg.get_type() == "MISSION_ACK":  # what a client said about our requests, for the log
                    self._event("gcs_mission_ack", link=link, result=msg.type, mission_type=msg.mission_type)
                for send in self.autopilot.handle(msg, peer):
                    self._send(send.link, send.msg, now)
        for send in self.missions.tick():
            self._send(send.link, send.msg, now)
        dt_sim = (now - self._last_wall) * self.config.speedup
        self._last_wall = now
        self._advance(self._sim_s + dt_sim)
        events = self.vehicle.drain_events()
        for msg in self.autopilot.events_to_messages(events):
            self._send(BROADCAST, msg, now)
        for event in events:
            self._event(event["event"], **{k: v for k, v in event.items() if k != "event"})
        for msg in self.autopilot.telemetry(self._sim_s):
            self._send(BROADCAST, msg, now)
        if self._radar is not None:
            for msg in self._radar.contacts(self._sim_s, self.vehicle, self._event):
                self._send(BROADCAST, msg, now)
            inside = self._radar.inside(self.vehicle.state.x, self.vehicle.state.y)
            for index in set(inside) - self._inside:  # the truth a flight test checks against
                self._event(
                    "inside_obstacle", obstacle_id=index, x=self.vehicle.state.x, y=self.vehicle.state.y
                )
            self._inside = set(inside)
        for conn in list(self.transport.connections.values()):
            conn.flush(now)

    def _advance(self, target_s: float) -> None:
        """Step the vehicle to simulated time target_s, logging the state on every log tick on the way
        (so the log keeps its rate even when the loop is late at a high speed-up)."""
        while self._sim_s < target_s:
            end = min(target_s, self._next_state_log) if self._log else target_s
            self.vehicle.step(end - self._sim_s)
            self._sim_s = end
            if self._log and self._sim_s >= self._next_state_log:
                self._next_state_log += STATE_LOG_PERIOD_S
                self._log.write(self._state_record())

    def _send(self, link: int, msg: Any, now: float) -> None:
        targets = (
            self.transport.connections.values()
            if link == BROADCAST
            else [c for c in [self.transport.connections.get(link)] if c is not None]
        )
        for conn in targets:
            conn.send(msg, now)
