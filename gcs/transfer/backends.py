"""Open a transfer backend by name: "native" (ours, over gcs.link) or "mavsdk"."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass

from gcs.link import open_link
from gcs.transfer.base import TransferConfig
from gcs.transfer.native_backend import NativeBackend

BACKENDS = ("native", "mavsdk")


@dataclass(frozen=True)
class ConnectOptions:
    url: str
    backend: str = "native"
    signing_key: str | None = None
    source_system: int = 255
    source_component: int = 190
    target_system: int | None = None
    connect_timeout_s: float = 10.0
    config: TransferConfig = TransferConfig()
    window: int | None = None
    strict: bool = False  # no pipelining beyond what the mission protocol describes


@contextmanager
def open_backend(options: ConnectOptions) -> Iterator[NativeBackend]:
    """Yield a connected backend (vehicle found); closed on exit. LinkError if nothing answers."""
    if options.backend == "mavsdk":
        from gcs.transfer.mavsdk_backend import MavsdkBackend

        backend = MavsdkBackend(
            options.url, timeout_s=options.connect_timeout_s, source_system=options.source_system,
            source_component=options.source_component, signing_key=options.signing_key,
        )
        with backend:
            yield backend  # type: ignore[misc]
        return
    if options.backend != "native":
        raise ValueError(f"backend must be one of {', '.join(BACKENDS)}, not {options.backend!r}")
    link = open_link(
        options.url, timeout_s=options.connect_timeout_s, source_system=options.source_system,
        source_component=options.source_component, signing_key=options.signing_key,
        sysid=options.target_system,
    )
    with link:
        yield NativeBackend(link, options.config, window=options.window, strict=options.strict)
