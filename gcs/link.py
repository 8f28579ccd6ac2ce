"""Connection strings -> Link: the only gcs module that touches sockets or serial ports.

A Link speaks MAVLink 2 with the ardupilotmega dialect on this connection only (pymavlink picks the
wire version from the MAVLINK20 environment variable process-wide; we install a v2 encoder on the
connection instead). It finds the vehicle from its HEARTBEAT, filters what the vehicle sends to us,
and with a signing key signs everything it sends and drops anything not signed with that key.
"""

from __future__ import annotations

import hashlib
import select
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.errors import GcsError

AUTOPILOT_NAMES = {mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA: "ardupilot", mavlink.MAV_AUTOPILOT_PX4: "px4"}
HEARTBEAT_PERIOD_S = 1.0
SIGNING_LINK_ID = 0


class LinkError(GcsError):
    """The link could not be opened, or the vehicle is not answering."""


@dataclass(frozen=True)
class Vehicle:
    sysid: int
    compid: int
    autopilot: str  # "ardupilot", "px4" or "other"
    mav_type: int

    @property
    def target(self) -> tuple[int, int]:
        return (self.sysid, self.compid)


def signing_secret(passphrase: str) -> bytes:
    """The 32-byte signing secret for a passphrase, as MAVProxy's `signing setup` derives it."""
    return hashlib.sha256(passphrase.encode("utf-8")).digest()


def parse_url(url: str) -> tuple[str, dict[str, Any]]:
    """MAVProxy-style connection string -> (pymavlink device, options); ValueError names the problem."""
    kind, _, rest = url.partition(":")
    if kind in ("tcp", "udpin", "udpout"):
        host, _, port = rest.rpartition(":")
        if not host or not port.isdigit() or not 0 < int(port) < 65536:
            raise ValueError(f"connection {url!r} needs the form {kind}:HOST:PORT")
        return f"{kind}:{host}:{port}", {}
    if url.startswith("/dev/") or url.upper().startswith("COM") or kind == "serial":
        device = rest if kind == "serial" else url
        path, _, baud = device.rpartition(":") if device.count(":") >= 1 else (device, "", "")
        if baud and not baud.isdigit():
            raise ValueError(f"serial connection {url!r}: baud rate {baud!r} is not a number")
        return (path or device), {"baud": int(baud) if baud else 57600}
    raise ValueError(
        f"connection {url!r}: it is not one of tcp:HOST:PORT, udpin:HOST:PORT, udpout:HOST:PORT or a "
        "serial device such as /dev/ttyUSB0:57600"
    )


class Link:
    """One MAVLink 2 connection to one vehicle; blocking receive with a timeout, no threads."""

    def __init__(
        self,
        url: str,
        *,
        source_system: int = 255,
        source_component: int = mavlink.MAV_COMP_ID_MISSIONPLANNER,
        signing_key: str | None = None,
        clock: Callable[[], float] = time.monotonic,
        accept_unsigned: bool = False,
    ) -> None:
        """`accept_unsigned`: with a signing key, still take unsigned messages (to see whether a
        vehicle has stopped signing); everything we send is signed either way."""
        if not 1 <= source_system <= 255 or not 0 <= source_component <= 255:
            raise LinkError(f"Our system id must be 1..255 and component id 0..255, got "
                            f"{source_system}/{source_component}.")
        try:
            device, options = parse_url(url)
        except ValueError as exc:
            raise LinkError(f"Cannot use the {exc}.") from exc
        try:
            self._conn = mavutil.mavlink_connection(
                device, source_system=source_system, source_component=source_component,
                dialect="ardupilotmega", retries=0, autoreconnect=False, **options,
            )
        except OSError as exc:
            raise LinkError(f"Cannot open {url}: {exc.strerror or exc}.") from exc
        # A v2 encoder/decoder on this connection only; WIRE_PROTOCOL_VERSION stops pymavlink from
        # swapping it (and setting MAVLINK20 process-wide) when it sees the first v2 frame.
        self._conn.mav = mavlink.MAVLink(self._conn, srcSystem=source_system, srcComponent=source_component)
        self._conn.mav.robust_parsing = True
        self._conn.WIRE_PROTOCOL_VERSION = "2.0"
        self.url = url
        self.source = (source_system, source_component)
        self.clock = clock
        self.vehicle: Vehicle | None = None
        self.rejected_signatures = 0
        # Shown every message recv returns, when set: a caller busy with one exchange (an upload)
        # keeps what else the vehicle said meanwhile rather than dropping it.
        self.observer: Callable[[Any], None] | None = None
        self.sent_frames = 0
        self._last_heartbeat_sent = -1e9
        self.signed = signing_key is not None
        if signing_key is not None:
            if not signing_key:
                raise LinkError("The signing key must not be empty.")
            self._conn.setup_signing(
                signing_secret(signing_key), sign_outgoing=True,
                allow_unsigned_callback=lambda _mav, _msg_id: accept_unsigned, link_id=SIGNING_LINK_ID,
            )

    # -- sending -----------------------------------------------------------------------------
    def send(self, msg: Any) -> None:
        """Send one message (a pymavlink v2 message object) as a MAVLink 2 frame."""
        try:
            self._conn.mav.send(msg)
        except OSError as exc:
            raise LinkError(f"The link to {self.url} failed while sending: {exc.strerror or exc}.") from exc
        self.sent_frames += 1

    def heartbeat(self) -> None:
        self.send(mavlink.MAVLink_heartbeat_message(
            mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, mavlink.MAV_STATE_ACTIVE, 3
        ))
        self._last_heartbeat_sent = self.clock()

    def _heartbeat_if_due(self) -> None:
        if self.clock() - self._last_heartbeat_sent >= HEARTBEAT_PERIOD_S and self._can_send():
            self.heartbeat()

    def _can_send(self) -> bool:
        # udpin learns where to send only from the first datagram it receives
        return not (isinstance(self._conn, mavutil.mavudp) and self._conn.udp_server
                    and self._conn.last_address is None)

    # -- receiving ---------------------------------------------------------------------------
    def recv(self, timeout_s: float) -> Any | None:
        """The next message from the vehicle (or from anyone before discovery), or None on timeout."""
        end = self.clock() + max(0.0, timeout_s)
        while True:
            self._heartbeat_if_due()
            msg = self._poll()
            if msg is not None:
                if self.observer is not None:
                    self.observer(msg)
                return msg
            left = end - self.clock()
            if left <= 0:
                return None
            self._wait_readable(min(left, HEARTBEAT_PERIOD_S))

    def _wait_readable(self, timeout_s: float) -> None:
        try:
            readable, _, _ = select.select([self._conn.fd], [], [], timeout_s)
        except (OSError, ValueError) as exc:
            raise LinkError(f"The link to {self.url} is closed.") from exc
        if readable and isinstance(self._conn, mavutil.mavtcp) and self._peer_closed():
            raise LinkError(f"The vehicle closed the connection {self.url}.")

    def _peer_closed(self) -> bool:
        try:
            return self._conn.port.recv(1, socket.MSG_PEEK | socket.MSG_DONTWAIT) == b""
        except BlockingIOError:
            return False
        except OSError:
            return True

    def _poll(self) -> Any | None:
        """Parse whatever bytes are already here; return the first message meant for us."""
        while True:
            try:
                msg = self._conn.recv_msg()
            except OSError as exc:
                raise LinkError(f"The link to {self.url} failed: {exc.strerror or exc}.") from exc
            if msg is None:
                return None
            kind = msg.get_type()
            if kind == "BAD_DATA":
                if "signature" in str(getattr(msg, "reason", "")).lower():
                    self.rejected_signatures += 1
                continue
            if self._for_us(msg):
                return msg

    def _for_us(self, msg: Any) -> bool:
        if self.vehicle is not None and msg.get_srcSystem() != self.vehicle.sysid:
            return False
        target = getattr(msg, "target_system", 0)
        return target in (0, self.source[0])

    def wait_vehicle(self, timeout_s: float, sysid: int | None = None) -> Vehicle:
        """Wait for an autopilot HEARTBEAT (GCS and other non-autopilot heartbeats are ignored)."""
        end = self.clock() + timeout_s
        if self._can_send():
            self.heartbeat()  # udpout/tcp peers may only start talking once they hear us
        while (left := end - self.clock()) > 0:
            msg = self.recv(left)
            if msg is None or msg.get_type() != "HEARTBEAT":
                continue
            if msg.type == mavlink.MAV_TYPE_GCS or msg.autopilot == mavlink.MAV_AUTOPILOT_INVALID:
                continue
            if sysid is not None and msg.get_srcSystem() != sysid:
                continue
            self.vehicle = Vehicle(
                sysid=msg.get_srcSystem(), compid=msg.get_srcComponent(),
                autopilot=AUTOPILOT_NAMES.get(msg.autopilot, "other"), mav_type=msg.type,
            )
            return self.vehicle
        hint = " (is the signing key right?)" if self.signed and self.rejected_signatures else ""
        if self.rejected_signatures and not self.signed:
            hint = " (it sends signed messages: give --signing-key)"
        raise LinkError(f"No vehicle heartbeat on {self.url} within {timeout_s:.1f} s{hint}.")

    # -- lifetime ----------------------------------------------------------------------------
    def close(self) -> None:
        self._conn.close()

    def __enter__(self) -> Link:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_link(
    url: str,
    *,
    timeout_s: float = 5.0,
    source_system: int = 255,
    source_component: int = mavlink.MAV_COMP_ID_MISSIONPLANNER,
    signing_key: str | None = None,
    sysid: int | None = None,
) -> Link:
    """Open `url` and wait for the vehicle's heartbeat; LinkError (a sentence) when nothing answers."""
    link = Link(url, source_system=source_system, source_component=source_component, signing_key=signing_key)
    try:
        link.wait_vehicle(timeout_s, sysid=sysid)
    except BaseException:
        link.close()
        raise
    return link


class LinePort:
    """UDP datagrams carrying text lines, e.g. an external radar's JSON contacts. Never blocks."""

    def __init__(self, host: str, port: int) -> None:
        import socket

        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.bind((host, port))
        except OSError as exc:
            self._sock.close()
            why = exc.strerror or exc
            raise LinkError(f"Cannot listen for radar lines on udp {host}:{port}: {why}.") from exc
        self._sock.setblocking(False)
        self.address = self._sock.getsockname()

    def poll(self) -> list[bytes]:
        """Every non-empty line that has arrived since the last poll."""
        lines: list[bytes] = []
        while True:
            try:
                data = self._sock.recv(65536)
            except (BlockingIOError, InterruptedError):
                return lines
            except OSError as exc:
                raise LinkError(f"The radar port {self.address} failed: {exc.strerror or exc}.") from exc
            lines += [line for line in data.splitlines() if line.strip()]

    def fileno(self) -> int:
        return self._sock.fileno()

    def wait(self, timeout_s: float) -> bool:
        """Until a datagram is waiting or `timeout_s` passes; True when one is."""
        import select

        ready, _, _ = select.select([self._sock], [], [], max(0.0, timeout_s))
        return bool(ready)

    def close(self) -> None:
        self._sock.close()


def open_line_port(url: str) -> LinePort:
    """`udpin:HOST:PORT` -> a LinePort listening there (port 0 picks a free one)."""
    kind, _, rest = url.partition(":")
    host, _, port = rest.rpartition(":")
    if kind != "udpin" or not host or not port.isdigit() or not 0 <= int(port) < 65536:
        raise LinkError(f"The radar input {url!r} needs the form udpin:HOST:PORT.")
    return LinePort(host, int(port))


def wait_for_tcp(host: str, port: int, deadline: float, *, alive: Callable[[], bool] = lambda: True,
                 clock: Callable[[], float] = time.monotonic) -> bool:
    """Until something accepts TCP connections at host:port (a process starting up); False once
    `deadline` (on `clock`) passes or `alive()` says the process is gone."""
    while alive():
        try:
            socket.create_connection((host, port), timeout=0.5).close()
            return True
        except OSError:
            if clock() > deadline:
                return False
            time.sleep(0.1)  # polling a port that is not open yet: nothing to wait on instead
    return False
