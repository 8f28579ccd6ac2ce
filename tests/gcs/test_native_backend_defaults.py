"""Which pipelining the native backend chooses for each autopilot (no I/O happens in __init__)."""

from types import SimpleNamespace

import pytest

from gcs.transfer.base import TransferConfig
from gcs.transfer.native_backend import NativeBackend


def backend(autopilot: str, **kw) -> NativeBackend:
    return NativeBackend(SimpleNamespace(vehicle=SimpleNamespace(autopilot=autopilot)), **kw)


def test_ardupilot_pipelines_uploads_and_downloads_by_default():
    b = backend("ardupilot")
    assert b.config.upload_window > 1 and b.config.push_ahead > 0
    assert b._download_config.window > 1


@pytest.mark.parametrize("kw", [{"strict": True}, {}])
def test_strict_protocol_and_px4_answer_requests_only(kw):
    b = backend("ardupilot" if kw else "px4", **kw)
    assert (b.config.upload_window, b.config.push_ahead, b._download_config.window) == (1, 0, 1)


def test_explicit_settings_are_kept():
    b = backend("ardupilot", config=TransferConfig(upload_window=4, push_ahead=2), window=8)
    assert (b.config.upload_window, b.config.push_ahead, b._download_config.window) == (4, 2, 8)
