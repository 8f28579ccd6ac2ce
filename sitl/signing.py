"""MAVLink 2 signing setup for one connection, keyed the way MAVProxy derives keys."""

from __future__ import annotations

import hashlib
import time
from typing import Any

# Signing timestamps count 10 microsecond units since 2015-01-01 00:00 UTC.
_EPOCH_2015 = 1420070400


def secret_from_passphrase(passphrase: str) -> bytes:
    """MAVProxy's `signing setup PASSPHRASE`: the 32-byte secret is SHA-256 of the passphrase."""
    return hashlib.sha256(passphrase.encode("utf-8")).digest()


def signing_timestamp(unix_time: float | None = None) -> int:
    now = time.time() if unix_time is None else unix_time
    return int((now - _EPOCH_2015) * 100_000)


def enable_signing(mavlink: Any, secret: bytes, link_id: int = 0) -> None:
    """Sign everything sent on `mavlink` and reject unsigned or wrongly signed input."""
    mavlink.signing.secret_key = secret
    mavlink.signing.link_id = link_id
    mavlink.signing.timestamp = signing_timestamp()
    mavlink.signing.sign_outgoing = True
    mavlink.signing.allow_unsigned_callback = None
