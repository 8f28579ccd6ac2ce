"""The faulty radio pipe and the packet splitter, with a fake clock."""

from __future__ import annotations

import random

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from sitl.faults import RADIO_BUFFER_BYTES, Faults, FaultyPipe
from sitl.frames import PacketSplitter


def packets(n: int, size: int = 40) -> list[bytes]:
    return [bytes([i % 256]) * size for i in range(n)]


def run(faults: Faults, seed: int, n: int = 2000) -> list[bytes]:
    pipe = FaultyPipe(faults, random.Random(seed))
    out = []
    for i, p in enumerate(packets(n)):
        pipe.push(p, now=i * 0.001)
        out += pipe.pop_due(i * 0.001)
    return out + pipe.pop_due(1e9)


def test_lossless_pipe_is_immediate_and_in_order():
    pipe = FaultyPipe(Faults(), random.Random(0))
    pipe.push(b"a", 1.0)
    pipe.push(b"b", 1.0)
    assert pipe.pop_due(1.0) == [b"a", b"b"]


def test_same_seed_same_deliveries_other_seed_differs():
    faults = Faults(loss=0.2, duplicate=0.05, reorder=0.05)
    assert run(faults, 7) == run(faults, 7)
    assert run(faults, 7) != run(faults, 8)


def test_loss_duplicate_reorder_rates():
    out = run(Faults(loss=0.2), 1)
    assert 0.75 < len(out) / 2000 < 0.85
    dup = run(Faults(duplicate=0.1), 1)
    assert 1.05 < len(dup) / 2000 < 1.15
    reordered = run(Faults(reorder=0.1), 1)
    assert sorted(reordered) == sorted(packets(2000)) and reordered != packets(2000)


def test_latency_delays_delivery():
    pipe = FaultyPipe(Faults(latency_ms=100), random.Random(0))
    pipe.push(b"x", 10.0)
    assert pipe.pop_due(10.099) == []
    assert pipe.next_due() == pytest.approx(10.1)
    assert pipe.pop_due(10.1) == [b"x"]


def test_bandwidth_queues_like_a_radio_and_drops_when_its_buffer_is_full():
    pipe = FaultyPipe(Faults(bandwidth=1000.0), random.Random(0))
    for _ in range(10):
        pipe.push(b"x" * 100, 0.0)  # 1000 bytes: one second of air time
    assert len(pipe.pop_due(0.5)) == 5
    assert len(pipe.pop_due(1.0)) == 5
    for _ in range(100):
        pipe.push(b"y" * 100, 2.0)
    assert pipe.lost == 100 - RADIO_BUFFER_BYTES // 100


def test_cut_loses_queued_and_new_packets_until_it_ends():
    pipe = FaultyPipe(Faults(latency_ms=50), random.Random(0))
    pipe.push(b"queued", 0.0)
    pipe.cut(0.01, 1.0)
    pipe.push(b"during", 0.5)
    assert pipe.pop_due(2.0) == []
    pipe.push(b"after", 1.2)
    assert pipe.pop_due(2.0) == [b"after"]


def test_bad_probabilities_are_refused_by_name():
    with pytest.raises(ValueError, match="loss"):
        Faults(loss=1.5)


def test_splitter_cuts_mavlink2_stream_into_packets_across_reads():
    m = mav.MAVLink(None, 1, 1)
    a = m.heartbeat_encode(1, 3, 0, 0, 0, 3).pack(m)
    b = m.mission_count_encode(255, 190, 7, 0).pack(m)
    stream = b"\x00garbage" + a + b
    splitter = PacketSplitter()
    got = splitter.feed(stream[:10]) + splitter.feed(stream[10:25]) + splitter.feed(stream[25:])
    assert got == [a, b]


def test_splitter_keeps_signature_with_signed_packets():
    m = mav.MAVLink(None, 1, 1)
    m.signing.secret_key = b"k" * 32
    m.signing.sign_outgoing = True
    signed = m.heartbeat_encode(1, 3, 0, 0, 0, 3).pack(m)
    assert PacketSplitter().feed(signed) == [signed]
