"""The simulator's own sockets: a TCP server (many clients, one after another or at once) or a UDP
endpoint, each client a `Connection` with its own MAVLink 2 parser/encoder and its own faulty radio.

This is deliberately separate from gcs/link.py so that the simulator cannot share the ground
station's bugs. Non-blocking sockets under one selector; the owner calls `poll(timeout)`.
"""

from __future__ import annotations

import random
import selectors
import socket
from collections.abc import Callable
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mav

from sitl.faults import Faults, FaultyPipe
from sitl.frames import PacketSplitter
from sitl.signing import enable_signing

_MAX_OUTBUF = 1 << 20  # a TCP client that stops reading this long is dropped


class Connection:
    """One client: bytes in -> faulty pipe -> parser; messages out -> encoder -> faulty pipe."""

    def __init__(
        self,
        link_id: int,
        write: Callable[[bytes], None],
        sysid: int,
        compid: int,
        faults: Faults,
        seed: int,
        secret: bytes | None,
    ) -> None:
        self.link_id = link_id
        self._write = write
        self.mav = mav.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.mav.robust_parsing = True
        if secret is not None:
            enable_signing(self.mav, secret)
        # Separate streams per direction and per client keep each one reproducible from the seed.
        self.inbound = FaultyPipe(faults, random.Random(f"{seed}:{link_id}:in"))
        self.outbound = FaultyPipe(faults, random.Random(f"{seed}:{link_id}:out"))
        self._splitter = PacketSplitter()
        self.rejected = 0  # packets refused by the parser (bad CRC, unsigned, wrong signature)
        self.closed = False

    def set_faults(self, faults: Faults) -> None:
        self.inbound.faults = faults
        self.outbound.faults = faults

    def cut(self, now: float, seconds: float) -> None:
        self.inbound.cut(now, seconds)
        self.outbound.cut(now, seconds)

    def received(self, data: bytes, now: float) -> None:
        for packet in self._splitter.feed(data):
            self.inbound.push(packet, now)

    def messages(self, now: float) -> list[Any]:
        out = []
        for packet in self.inbound.pop_due(now):
            for msg in self.mav.parse_buffer(packet) or []:
                if msg.get_type() == "BAD_DATA":
                    self.rejected += 1
                else:
                    out.append(msg)
        return out

    def send(self, msg: Any, now: float) -> None:
        packet = msg.pack(self.mav)
        self.mav.seq = (self.mav.seq + 1) % 256
        self.outbound.push(bytes(packet), now)

    def flush(self, now: float) -> None:
        data = b"".join(self.outbound.pop_due(now))
        if data and not self.closed:
            self._write(data)

    def next_due(self) -> float | None:
        times = [t for t in (self.inbound.next_due(), self.outbound.next_due()) if t is not None]
        return min(times) if times else None


class Transport:
    """Listens on tcpin:HOST:PORT or udpin:HOST:PORT and keeps the Connections."""

    def __init__(
        self, listen: str, make_connection: Callable[[int, Callable[[bytes], None]], Connection]
    ) -> None:
        scheme, host, port = listen.split(":")
        self.scheme = scheme
        self._make = make_connection
        self._selector = selectors.DefaultSelector()
        self.connections: dict[int, Connection] = {}
        self._next_link = 0
        self._tcp_out: dict[int, bytearray] = {}
        self._socks: dict[int, socket.socket] = {}
        self._udp_links: dict[tuple[str, int], int] = {}
        self._closed = False
        if scheme == "tcpin":
            self._server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            self._server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            self._server.bind((host, int(port)))
            self._server.listen(8)
        else:
            self._server = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self._server.bind((host, int(port)))
        self._server.setblocking(False)
        self._selector.register(self._server, selectors.EVENT_READ, ("server", None))
        self.address = self._server.getsockname()

    @property
    def connect_url(self) -> str:
        host, port = self.address
        return f"tcp:{host}:{port}" if self.scheme == "tcpin" else f"udpout:{host}:{port}"

    def wait(self, timeout: float) -> list[tuple[Any, int]]:
        """Block until a socket is ready (or timeout); returns what `handle` should process."""
        return self._selector.select(timeout)

    def handle(self, ready: list[tuple[Any, int]], now: float) -> None:
        for key, events in ready:
            kind, link = key.data
            if kind == "server":
                self._on_server_readable(now)
            elif link in self.connections and events & selectors.EVENT_READ:
                self._on_tcp_readable(link, now)
            if kind == "tcp" and link in self.connections and events & selectors.EVENT_WRITE:
                self._drain_tcp(link)

    def _new_link(self, write: Callable[[bytes], None]) -> Connection:
        link = self._next_link
        self._next_link += 1
        conn = self._make(link, write)
        self.connections[link] = conn
        return conn

    def _on_server_readable(self, now: float) -> None:
        if self.scheme == "tcpin":
            try:
                sock, _ = self._server.accept()
            except (BlockingIOError, InterruptedError):
                return
            sock.setblocking(False)
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            conn = self._new_link(lambda data, link=self._next_link: self._write_tcp(link, data))
            self._socks[conn.link_id] = sock
            self._tcp_out[conn.link_id] = bytearray()
            self._selector.register(sock, selectors.EVENT_READ, ("tcp", conn.link_id))
            return
        while True:
            try:
                data, addr = self._server.recvfrom(65536)
            except (BlockingIOError, InterruptedError):
                return
            except ConnectionResetError:  # ICMP port unreachable from a client that left
                continue
            link = self._udp_links.get(addr)
            if link is None:
                conn = self._new_link(lambda payload, addr=addr: self._write_udp(addr, payload))
                self._udp_links[addr] = conn.link_id
                link = conn.link_id
            self.connections[link].received(data, now)

    def _on_tcp_readable(self, link: int, now: float) -> None:
        sock = self._socks[link]
        try:
            data = sock.recv(65536)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            data = b""
        if not data:
            self.close_link(link)
            return
        self.connections[link].received(data, now)

    def _write_tcp(self, link: int, data: bytes) -> None:
        buf = self._tcp_out.get(link)
        if buf is None:
            return
        buf += data
        if len(buf) > _MAX_OUTBUF:
            self.close_link(link)
            return
        self._drain_tcp(link)

    def _drain_tcp(self, link: int) -> None:
        buf, sock = self._tcp_out.get(link), self._socks.get(link)
        if buf is None or sock is None:
            return
        try:
            sent = sock.send(buf) if buf else 0
            del buf[:sent]
        except (BlockingIOError, InterruptedError):
            pass
        except OSError:
            self.close_link(link)
            return
        events = selectors.EVENT_READ | (selectors.EVENT_WRITE if buf else 0)
        self._selector.modify(sock, events, ("tcp", link))

    def _write_udp(self, addr: tuple[str, int], data: bytes) -> None:
        # The packets were joined for TCP; UDP needs one datagram per packet.
        for packet in PacketSplitter().feed(data):
            try:
                self._server.sendto(packet, addr)
            except OSError:
                return

    def close_link(self, link: int) -> None:
        conn = self.connections.pop(link, None)
        if conn is not None:
            conn.closed = True
        sock = self._socks.pop(link, None)
        self._tcp_out.pop(link, None)
        if sock is not None:
            self._selector.unregister(sock)
            sock.close()

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for link in list(self._socks):
            self.close_link(link)
        self._selector.unregister(self._server)
        self._server.close()
        self._selector.close()
