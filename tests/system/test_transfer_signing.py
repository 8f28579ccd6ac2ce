"""MAVLink 2 signing end to end: only a client with the vehicle's key can upload or arm."""

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.link import Link, LinkError, Vehicle, open_link
from gcs.transfer.base import TransferConfig
from gcs.transfer.compare import compare
from gcs.transfer.native_backend import NativeBackend
from gcs.transfer.results import TransferError
from sitl import Sitl, SitlConfig
from sitl.sample_missions import survey_mission

KEY = "mission-critical"
SHORT = TransferConfig(timeout_s=0.2, item_timeout_s=0.05, retries=3)


@pytest.fixture
def sim():
    with Sitl(SitlConfig(listen="tcpin:127.0.0.1:0", signing_key=KEY, boot_no_space_s=0)) as s:
        yield s


def arm(link: Link) -> None:
    link.send(mavlink.MAVLink_command_long_message(
        1, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 21196, 0, 0, 0, 0, 0))  # 21196: force


def ack_for_arm(link: Link, timeout_s: float) -> object | None:
    end = link.clock() + timeout_s
    while (left := end - link.clock()) > 0:
        msg = link.recv(left)
        if msg is not None and msg.get_type() == "COMMAND_ACK" and msg.command == 400:
            return msg
    return None


def wait_rejections(link: Link, sim: Sitl, above: int, timeout_s: float = 2.0) -> int:
    """Drive the link until the vehicle has refused more packets than `above` (or time is up)."""
    end = link.clock() + timeout_s
    while sim.rejected_packets() <= above and link.clock() < end:
        link.recv(0.05)
    return sim.rejected_packets()


def test_right_key_uploads_and_arms(sim):
    mission = survey_mission(20)
    with open_link(sim.connect_url, signing_key=KEY, timeout_s=5) as link:
        NativeBackend(link, SHORT).upload(mission, 0)
        assert compare(mission, sim.mission(0), autopilot="ardupilot") == []
        arm(link)
        ack = ack_for_arm(link, 2.0)
        assert ack is not None and ack.result == mavlink.MAV_RESULT_ACCEPTED
    assert sim.state()["armed"] is True


def test_unsigned_client_cannot_upload_or_arm(sim):
    before = sim.mission(0)
    with open_link(sim.connect_url, timeout_s=5) as link:  # no key: signed heartbeats still parse
        refused = sim.rejected_packets()
        with pytest.raises(TransferError, match="stopped answering"):
            NativeBackend(link, SHORT).upload(survey_mission(20), 0)
        arm(link)
        assert ack_for_arm(link, 0.5) is None
        assert wait_rejections(link, sim, refused) > refused
    assert sim.mission(0) == before and sim.state()["armed"] is False


def test_wrong_key_client_sees_nothing_and_changes_nothing(sim):
    before = sim.mission(0)
    with pytest.raises(LinkError, match="is the signing key right"):
        open_link(sim.connect_url, signing_key="guess", timeout_s=1.0)
    link = Link(sim.connect_url, signing_key="guess")
    with link:
        link.vehicle = Vehicle(sysid=1, compid=1, autopilot="ardupilot", mav_type=1)
        refused = sim.rejected_packets()
        arm(link)
        with pytest.raises(TransferError):
            NativeBackend(link, SHORT).upload(survey_mission(20), 0)
        assert wait_rejections(link, sim, refused) > refused
        assert link.rejected_signatures > 0  # and we refused everything the vehicle said
    assert sim.mission(0) == before and sim.state()["armed"] is False
