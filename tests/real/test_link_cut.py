"""A link cut in the middle of an upload to a real autopilot: the session puts the backup back,
verifies it, and says so.

The cut is made by tests/real/relay.py between our station and the vehicle. ArduPlane writes each
item as it arrives, so the cut leaves it holding half a new mission; PX4 writes into its other
mission slot and keeps the old one. Either way the vehicle must end with exactly its old mission.
"""

from __future__ import annotations

from dataclasses import replace

import pytest

from gcs.transfer.backends import ConnectOptions, open_backend
from gcs.transfer.base import TransferConfig
from gcs.transfer.compare import verify
from gcs.transfer.session import TransactionalUpload, UploadNotVerified
from missions.items import MissionSet
from sitl.sample_missions import survey_mission
from tests.real.autopilots import HOME
from tests.real.raw import RawLink
from tests.real.relay import Relay

# A short patience (vehicle_resend_s) so the cut breaks the upload within its single attempt.
FAST = TransferConfig(timeout_s=0.3, item_timeout_s=0.1, retries=3, vehicle_resend_s=0.1)
CUT_S = 3.0


def _mission(n: int, autopilot: str):
    items = survey_mission(n, lat=HOME[0], lon=HOME[1])
    if autopilot == "px4":  # no home line: item 0 is the first thing to fly
        items = tuple(replace(i, seq=i.seq - 1, current=0) for i in items[1:])
    return items


def test_link_cut_mid_upload_restores_the_previous_mission(vehicle, tmp_path):
    old, new = _mission(40, vehicle.autopilot), _mission(200, vehicle.autopilot)
    with RawLink(vehicle.connect_url) as raw:
        assert raw.upload(list(old)) == 0
        before = raw.download()
    assert verify(old, before, autopilot=vehicle.autopilot).verified

    with Relay(vehicle.connect_url) as relay:
        with open_backend(ConnectOptions(url=relay.url, config=FAST)) as transfer:
            cut: list[int] = []

            def cut_at_half(phase: str, done: int, total: int) -> None:
                if phase == "upload mission" and done >= total // 2 and not cut:
                    cut.append(done)
                    relay.cut(CUT_S)  # nothing in or out; the sockets stay open

            said: list[str] = []
            session = TransactionalUpload(transfer, state_dir=tmp_path, attempts=1, restore_attempts=8,
                                          progress=cut_at_half, say=said.append)
            with pytest.raises(UploadNotVerified) as caught:
                session.run(MissionSet(mission=new))

    assert cut, "the link was never cut"
    message = str(caught.value)
    assert "could not be uploaded and verified" in message
    assert f"now holds its previous mission ({len(old)} items, restored and verified)" in message
    assert caught.value.report.restored and not caught.value.report.verified
    assert caught.value.report.backup_files[0].exists()
    with RawLink(vehicle.connect_url) as raw:
        after = raw.download()
    # exactly the old mission, item for item, as the vehicle stores it
    assert verify(old, after, autopilot=vehicle.autopilot).verified
    assert [(i.command, i.x, i.y) for i in after[1:]] == [(i.command, i.x, i.y) for i in before[1:]]
