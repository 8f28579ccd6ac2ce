"""Mission upload and download with pymavlink alone, so that what a real autopilot stores is read
without our own transfer code in the way (the storage-table and conformance tests rely on it)."""

from __future__ import annotations

import time
from dataclasses import dataclass

from pymavlink import mavutil

from gcs.transfer.wire import opaque_id
from missions.items import RawItem

SETTLE_READS = 10  # see _roundtrip: PX4 may answer with its previous list for a few ms


@dataclass
class RawLink:
    url: str
    timeout_s: float = 3.0

    def __enter__(self) -> RawLink:
        self.link = mavutil.mavlink_connection(self.url, source_system=246, source_component=190)
        if self.link.wait_heartbeat(timeout=10) is None:
            raise TimeoutError(f"no heartbeat on {self.url}")
        self.sysid, self.compid = self.link.target_system, self.link.target_component
        self.acked_id: dict[int, int | None] = {}  # mission type -> opaque_id of its last upload
        return self

    def __exit__(self, *_exc: object) -> None:
        self.link.close()

    def recv(self, types: list[str]) -> object:
        msg = self.link.recv_match(type=types, blocking=True, timeout=self.timeout_s)
        if msg is None:
            raise TimeoutError(f"no {' or '.join(types)} within {self.timeout_s} s")
        return msg

    def upload(self, items: list[RawItem], mission_type: int = 0) -> int:
        """Send `items`; the MAV_MISSION_RESULT of the vehicle's final MISSION_ACK."""
        self.link.mav.mission_count_send(self.sysid, self.compid, len(items), mission_type)
        while True:
            msg = self.recv(["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"])
            if msg.get_type() == "MISSION_ACK":
                if msg.mission_type == mission_type:
                    self.acked_id[mission_type] = opaque_id(msg)
                    return msg.type
                continue
            it = items[msg.seq]
            self.link.mav.mission_item_int_send(
                self.sysid, self.compid, it.seq, it.frame, it.command, 0, it.autocontinue,
                it.param1, it.param2, it.param3, it.param4, it.x, it.y, it.z, mission_type)

    def download(self, mission_type: int = 0) -> list[RawItem]:
        """What the vehicle holds. After an upload whose ACK named the list (PX4's CRC32), read
        again while the vehicle still reports another id: PX4 answers with its previous mission
        for a few milliseconds after the ACK (see gcs/transfer/session.py `_read_back`)."""
        for _ in range(SETTLE_READS):
            items, listed_id = self._download_once(mission_type)
            wanted = self.acked_id.get(mission_type)
            if wanted is None or listed_id == wanted:
                break
            self.drain(0.05)  # the vehicle's stream keeps coming meanwhile: read it, do not sleep
        return items

    def download_expecting(self, commands: list[int], mission_type: int = 0) -> list[RawItem]:
        """A download read again while its commands are not `commands`: under load PX4 was seen to
        name the new list's id in MISSION_COUNT and still answer an item of the previous list."""
        for _ in range(SETTLE_READS):
            items = self.download(mission_type)
            if [i.command for i in items] == commands:
                break
            self.drain(0.05)
        return items

    def drain(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0:
            self.link.recv_match(blocking=True, timeout=left)

    def _download_once(self, mission_type: int) -> tuple[list[RawItem], int | None]:
        self.link.mav.mission_request_list_send(self.sysid, self.compid, mission_type)
        counted = self.recv(["MISSION_COUNT"])
        count, listed_id = counted.count, opaque_id(counted)
        out = []
        for seq in range(count):
            self.link.mav.mission_request_int_send(self.sysid, self.compid, seq, mission_type)
            while True:
                m = self.recv(["MISSION_ITEM_INT", "MISSION_ACK"])
                if m.get_type() == "MISSION_ACK":  # the list changed under us (seq past its end)
                    return out, None
                if m.seq == seq:
                    break
            out.append(RawItem(seq=m.seq, frame=m.frame, command=m.command, current=m.current,
                               autocontinue=m.autocontinue, param1=m.param1, param2=m.param2,
                               param3=m.param3, param4=m.param4, x=m.x, y=m.y, z=m.z,
                               mission_type=m.mission_type))
        self.link.mav.mission_ack_send(self.sysid, self.compid, 0, mission_type)
        return out, listed_id

    def clear(self, mission_type: int = 0) -> int:
        self.link.mav.mission_clear_all_send(self.sysid, self.compid, mission_type)
        return self.recv(["MISSION_ACK"]).type
