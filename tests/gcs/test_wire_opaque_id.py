"""The vehicle's list id (MAVLink 2 `opaque_id`), read from the payload pymavlink does not decode."""

import struct

from pymavlink.dialects.v20 import ardupilotmega as mav

from gcs.transfer.wire import opaque_id


class Received:
    """A message as the link hands it over: its type and the bytes it came in."""

    def __init__(self, kind: str, payload: bytes) -> None:
        self.kind, self.buf = kind, bytes([0xFD, len(payload)]) + bytes(8) + payload + bytes(2)

    def get_type(self) -> str:
        return self.kind

    def get_msgbuf(self) -> bytes:
        return self.buf


def test_ack_count_and_current_carry_the_id_after_their_own_fields():
    crc = 0xD05B_1A40
    assert opaque_id(Received("MISSION_ACK", bytes([1, 190, 0, 0]) + struct.pack("<I", crc))) == crc
    count = struct.pack("<HBBB", 30, 1, 190, 0) + struct.pack("<I", crc)
    assert opaque_id(Received("MISSION_COUNT", count)) == crc
    current = struct.pack("<HHBB", 3, 30, 2, 0) + struct.pack("<I", crc)
    assert opaque_id(Received("MISSION_CURRENT", current)) == crc


def test_trimmed_zero_bytes_and_firmware_without_the_field_give_none():
    assert opaque_id(Received("MISSION_ACK", bytes([1, 190]))) is None  # ArduPlane: trimmed to 2
    assert opaque_id(Received("MISSION_ACK", bytes([1, 190, 0, 0, 0, 0, 0, 0]))) is None
    # trailing zero bytes of the id itself are trimmed by MAVLink 2 too
    assert opaque_id(Received("MISSION_ACK", bytes([1, 190, 0, 0, 0x2A]))) == 0x2A


def test_a_packed_message_without_the_extension_has_no_id():
    link = mav.MAVLink(None, 1, 1)
    msg = mav.MAVLink_mission_ack_message(1, 190, 0, 0)
    msg.pack(link)
    assert opaque_id(msg) is None
    assert opaque_id(mav.MAVLink_heartbeat_message(1, 3, 0, 0, 4, 3)) is None
