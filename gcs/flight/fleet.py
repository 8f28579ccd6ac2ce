"""Which vehicle flies which of the scenario's UAVs, and the first upload to all of them."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from gcs.errors import GcsError
from gcs.flight.ports import FlightError, VehiclePort
from missions.items import MissionSet


@dataclass(frozen=True, kw_only=True)
class UavTarget:
    """Which vehicle flies the scenario's UAV number `index`."""

    index: int
    name: str
    connect: str
    sysid: int | None = None


def uav_targets(tables: Mapping[str, Any], default_connect: str | None,
                only: str | None = None) -> list[UavTarget]:
    """Read each [[uav]]'s `connect` and `sysid` (falling back to --connect); errors name the field.
    `only`: just the UAV of that name."""
    out = []
    for i, t in enumerate(tables.get("uav", [])):
        name = t.get("name", f"uav{i + 1}")
        if only is not None and name != only:
            continue
        connect = t.get("connect", default_connect)
        if connect is None:
            raise FlightError(f"uav[{i}] ('{name}') has no vehicle to fly it: give --connect URL or "
                              "connect = \"tcp:HOST:PORT\" in its [[uav]] table.")
        if not isinstance(connect, str) or not connect:
            raise FlightError(f"uav[{i}].connect must be a connection string such as \"tcp:127.0.0.1:5760\".")
        sysid = t.get("sysid")
        bad = isinstance(sysid, bool) or not isinstance(sysid, int) or not 1 <= sysid <= 255
        if sysid is not None and bad:
            raise FlightError(f"uav[{i}].sysid must be an integer 1..255, not {sysid!r}.")
        out.append(UavTarget(index=i, name=name, connect=connect, sysid=sysid))
    if not out:
        raise FlightError("The scenario has no [[uav]] table.")
    return out


@dataclass(kw_only=True)
class UploadOutcome:
    target: UavTarget
    ok: bool
    seconds: float = 0.0
    counts: dict[str, int] = field(default_factory=dict)
    error: str = ""


def upload_all(
    targets: Sequence[UavTarget],
    missions_for: Callable[[UavTarget], MissionSet],
    open_vehicle: Callable[[UavTarget], VehiclePort],
    *,
    clock: Callable[[], float] = time.monotonic,
) -> tuple[list[UploadOutcome], dict[str, VehiclePort]]:
    """Open and upload every UAV's missions, going on past failures so each one is named.

    Returns the outcomes and the open vehicles (the caller closes them); raises nothing itself:
    `require_all` turns failures into one error."""
    outcomes: list[UploadOutcome] = []
    ports: dict[str, VehiclePort] = {}
    for target in targets:
        t0 = clock()
        try:
            port = open_vehicle(target)
            ports[target.name] = port
            missions = missions_for(target)
            seconds = port.upload(missions)
        except GcsError as exc:
            outcomes.append(UploadOutcome(target=target, ok=False, seconds=clock() - t0, error=str(exc)))
            continue
        counts = {k: len(getattr(missions, k)) for k in ("mission", "fence", "rally")}
        outcomes.append(UploadOutcome(target=target, ok=True, seconds=seconds, counts=counts))
    return outcomes, ports


def require_all(outcomes: Sequence[UploadOutcome]) -> None:
    failed = [o for o in outcomes if not o.ok]
    if not failed:
        return
    done = [o.target.name for o in outcomes if o.ok]
    lines = "; ".join(f"{o.target.name} ({o.target.connect}): {o.error}" for o in failed)
    rest = f" Uploaded and verified: {', '.join(done)}." if done else " No UAV was uploaded."
    raise FlightError(f"{len(failed)} of {len(outcomes)} UAV upload(s) failed: {lines}.{rest}")

