"""Split a MAVLink byte stream into whole packets, so faults act on packets, not on bytes.

Only the framing (start byte, length, signature flag) is read here; checksums and signatures are
left to the connection's pymavlink parser, which sees the packets that survive the link.
"""

from __future__ import annotations

_V1_START, _V2_START = 0xFE, 0xFD
_V1_OVERHEAD = 8  # start, len, seq, sys, comp, msgid, crc(2)
_V2_OVERHEAD = 12  # start, len, incompat, compat, seq, sys, comp, msgid(3), crc(2)
_SIGNATURE_LEN = 13
_MAX_RESYNC_KEEP = 280


class PacketSplitter:
    """Feed bytes, get complete packets; garbage before a start byte is dropped."""

    def __init__(self) -> None:
        self._buf = bytearray()

    def feed(self, data: bytes) -> list[bytes]:
        self._buf += data
        packets: list[bytes] = []
        while True:
            start = self._find_start()
            if start < 0:
                self._buf.clear()
                return packets
            del self._buf[:start]
            if len(self._buf) < 3:
                return packets
            length = self._packet_length()
            if len(self._buf) < length:
                if len(self._buf) > _MAX_RESYNC_KEEP:  # cannot be a packet: resync
                    del self._buf[:1]
                    continue
                return packets
            packets.append(bytes(self._buf[:length]))
            del self._buf[:length]

    def _find_start(self) -> int:
        for i, byte in enumerate(self._buf):
            if byte in (_V1_START, _V2_START):
                return i
        return -1

    def _packet_length(self) -> int:
        payload = self._buf[1]
        if self._buf[0] == _V1_START:
            return payload + _V1_OVERHEAD
        signed = self._buf[2] & 0x01
        return payload + _V2_OVERHEAD + (_SIGNATURE_LEN if signed else 0)
