"""Putting a MAVLink 2 signing key on a vehicle (SETUP_SIGNING) and taking it off, each checked.

SETUP_SIGNING has no answer in the protocol, so it goes out a few times and the outcome is read
from the vehicle itself: a vehicle holding our key signs what it sends once it hears signed
traffic (ArduPlane 4.7 does so on every link), one without a key sends unsigned. A link with our
key and no unsigned input only ever sees the first kind, so its heartbeat is the proof.

What ArduPlane does with a key (seen on 4.7 SITL): unsigned messages are dropped on SERIAL1 and
up; SERIAL0 is its "secure channel" (USB on a flight controller) and takes unsigned input anyway.
"""

from __future__ import annotations

from dataclasses import dataclass

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from gcs.errors import GcsError
from gcs.link import Link, LinkError, Vehicle, signing_secret
from sitl.signing import signing_timestamp

SETUP_REPEATS = 3  # no answer comes, so a lossy link gets the message more than once
REPEAT_GAP_S = 0.2
UNSIGNED_PROOF_HEARTBEATS = 3  # heartbeats to wait for an unsigned one after a key is removed


class SigningSetupError(GcsError):
    """The vehicle does not show the signing state we asked for."""


@dataclass(frozen=True)
class SigningOutcome:
    vehicle: Vehicle
    signing: bool  # the vehicle signs with the key now


def install_key(url: str, passphrase: str, *, timeout_s: float = 10.0, old_passphrase: str | None = None
                ) -> SigningOutcome:
    """Give the vehicle the key from `passphrase`, then prove it signs with it.

    `old_passphrase`: the key the vehicle holds now, if any (a vehicle with a key refuses an
    unsigned SETUP_SIGNING on all but its secure channel).
    """
    if not passphrase:
        raise SigningSetupError("The signing key must not be empty.")
    with _open(url, timeout_s, old_passphrase) as link:
        _send_setup(link, signing_secret(passphrase), signing_timestamp())
    try:
        with _open(url, timeout_s, passphrase) as proof:
            vehicle = proof.vehicle
    except LinkError as exc:
        raise SigningSetupError(
            f"The vehicle on {url} was sent the key but does not sign with it ({exc}). It may not "
            "support signing, or it refuses SETUP_SIGNING on this link: give --old-key if it "
            "already holds a key.") from None
    assert vehicle is not None
    return SigningOutcome(vehicle, signing=True)


def remove_key(url: str, passphrase: str, *, timeout_s: float = 10.0) -> SigningOutcome:
    """Clear the vehicle's key (all zeros, as MAVProxy's `signing remove`), then prove it no longer
    signs: with the key on our side and unsigned input allowed, its heartbeats arrive unsigned."""
    with _open(url, timeout_s, passphrase) as link:
        _send_setup(link, bytes(32), 0)
    link = Link(url, signing_key=passphrase, accept_unsigned=True)
    with link:
        vehicle = link.wait_vehicle(timeout_s)
        for _ in range(UNSIGNED_PROOF_HEARTBEATS):
            msg = _next_heartbeat(link, timeout_s)
            if msg is not None and not msg.get_signed():
                return SigningOutcome(vehicle, signing=False)
    raise SigningSetupError(f"The vehicle on {url} still signs what it sends after its key was cleared.")


def _open(url: str, timeout_s: float, passphrase: str | None) -> Link:
    link = Link(url, signing_key=passphrase)
    try:
        link.wait_vehicle(timeout_s)
    except BaseException:
        link.close()
        raise
    return link


def _send_setup(link: Link, secret: bytes, initial_timestamp: int) -> None:
    assert link.vehicle is not None
    sysid, compid = link.vehicle.target
    message = mavlink.MAVLink_setup_signing_message(sysid, compid, list(secret), initial_timestamp)
    for _ in range(SETUP_REPEATS):
        link.send(message)
        link.recv(REPEAT_GAP_S)  # spaced out; what arrives meanwhile is of no interest


def _next_heartbeat(link: Link, timeout_s: float) -> object | None:
    assert link.vehicle is not None
    end = link.clock() + timeout_s
    while (left := end - link.clock()) > 0:
        msg = link.recv(left)
        if msg is not None and msg.get_type() == "HEARTBEAT" and msg.get_srcSystem() == link.vehicle.sysid \
                and msg.autopilot != mavlink.MAV_AUTOPILOT_INVALID:
            return msg
    return None
