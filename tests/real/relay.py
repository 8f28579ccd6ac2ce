"""A byte relay between a ground station and a real autopilot that can cut the link on demand.

The real autopilots have no fault injection of their own, so a link cut mid-upload is made here:
while cut, bytes in both directions are dropped and the sockets stay open, as when a radio fades.
"""

from __future__ import annotations

import socket
import threading
import time


class Relay:
    """TCP (ArduPlane: connect to its server) or UDP (PX4: take its packets on its GCS port)."""

    def __init__(self, vehicle_url: str) -> None:
        kind, host, port = vehicle_url.split(":")
        self.kind, self.vehicle = kind, (host, int(port))
        self.cut_until = 0.0
        self.stopped = threading.Event()
        self.threads: list[threading.Thread] = []
        if kind == "tcp":
            self.server = socket.create_server(("127.0.0.1", 0))
            self.url = f"tcp:127.0.0.1:{self.server.getsockname()[1]}"
            self._spawn(self._accept)
        else:  # udpin:HOST:PORT where the vehicle sends; our station listens on a port of its own
            self.from_vehicle = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self.from_vehicle.bind(self.vehicle)
            self.to_station = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self.to_station.bind(("127.0.0.1", 0))
            probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            probe.bind(("127.0.0.1", 0))
            self.station = ("127.0.0.1", probe.getsockname()[1])
            probe.close()
            self.url = f"udpin:127.0.0.1:{self.station[1]}"
            self.vehicle_addr: tuple[str, int] | None = None
            self._spawn(self._udp_up)
            self._spawn(self._udp_down)

    def cut(self, seconds: float) -> None:
        self.cut_until = time.monotonic() + seconds

    def _open(self) -> bool:
        return time.monotonic() >= self.cut_until

    def _spawn(self, target) -> None:
        t = threading.Thread(target=target, daemon=True)
        t.start()
        self.threads.append(t)

    def _accept(self) -> None:
        self.server.settimeout(0.2)
        while not self.stopped.is_set():
            try:
                station, _ = self.server.accept()
            except TimeoutError:
                continue
            vehicle = socket.create_connection(self.vehicle)
            self._spawn(lambda a=station, b=vehicle: self._pipe(a, b))
            self._spawn(lambda a=station, b=vehicle: self._pipe(b, a))

    def _pipe(self, src: socket.socket, dst: socket.socket) -> None:
        src.settimeout(0.2)
        while not self.stopped.is_set():
            try:
                data = src.recv(65536)
            except TimeoutError:
                continue
            except OSError:
                break
            if not data:
                break
            if self._open():
                try:
                    dst.sendall(data)
                except OSError:
                    break
        for s in (src, dst):
            try:
                s.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass

    def _udp_up(self) -> None:  # vehicle -> station
        self.from_vehicle.settimeout(0.2)
        while not self.stopped.is_set():
            try:
                data, self.vehicle_addr = self.from_vehicle.recvfrom(65536)
            except TimeoutError:
                continue
            if self._open():
                self.to_station.sendto(data, self.station)

    def _udp_down(self) -> None:  # station -> vehicle
        self.to_station.settimeout(0.2)
        while not self.stopped.is_set():
            try:
                data, _ = self.to_station.recvfrom(65536)
            except TimeoutError:
                continue
            if self._open() and self.vehicle_addr is not None:
                self.from_vehicle.sendto(data, self.vehicle_addr)

    def close(self) -> None:
        self.stopped.set()
        for t in self.threads:
            t.join(timeout=1)
        for name in ("server", "from_vehicle", "to_station"):
            if hasattr(self, name):
                getattr(self, name).close()

    def __enter__(self) -> Relay:
        return self

    def __exit__(self, *_exc: object) -> None:
        self.close()
