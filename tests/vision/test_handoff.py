import multiprocessing as mp
import struct
import time

import numpy as np
import pytest

from fvs_rsi.vision.handoff import RING_SLOTS, Handoff
from fvs_rsi.vision.observation import HoleObservation


def obs(seq: int, found: bool = True) -> HoleObservation:
    t = np.eye(4)
    t[:3, 3] = (seq * 1e-3, -seq * 2e-3, 0.6)
    return HoleObservation(
        seq, seq * 0.5, found, None if found else "no_hole", t if found else None,
        0.02 if found else None, 0.9 if found else 0.0,
    )  # fmt: skip


def test_observation_round_trip():
    h = Handoff()
    assert h.latest_observation() is None and h.last_observation_seq() == 0
    h.publish_observation(obs(3))
    got = h.latest_observation()
    assert got.seq == 3 and got.found and got.reason is None and got.quality == 0.9
    np.testing.assert_array_equal(got.t_cam_hole, obs(3).t_cam_hole)
    h.publish_observation(obs(4, found=False))
    got = h.latest_observation()
    assert (got.seq, got.found, got.reason, got.t_cam_hole, got.radius_m) == (
        4, False, "no_hole", None, None,
    )  # fmt: skip


def test_a_write_in_progress_or_a_torn_record_is_not_read():
    h = Handoff()
    h.publish_observation(obs(1))
    buf = memoryview(h.shared).cast("B")
    (count,) = struct.unpack_from("<Q", buf, 0)
    struct.pack_into("<Q", buf, 0, count + 1)  # odd: a writer is in the middle
    assert h.latest_observation() is None
    struct.pack_into("<Q", buf, 0, count)
    assert h.latest_observation().seq == 1
    buf[20] ^= 0xFF  # a torn byte in the record: the CRC catches it
    assert h.latest_observation() is None


def test_tcp_ring_keeps_the_newest_samples_in_time_order():
    h = Handoff()
    assert h.latest_tcp_pose() is None and h.tcp_poses() == []
    for k in range(RING_SLOTS + 10):
        t = np.eye(4)
        t[0, 3] = k
        h.publish_tcp_pose(k * 0.004, t)
    samples = h.tcp_poses()
    assert len(samples) == RING_SLOTS
    assert [s[1][0, 3] for s in samples] == list(range(10, RING_SLOTS + 10))
    assert h.latest_tcp_pose()[0] == pytest.approx((RING_SLOTS + 9) * 0.004)


def test_status_beat_and_error():
    h = Handoff()
    h.beat(1.5)
    h.beat(2.5, "RuntimeError: no device")
    assert h.status() == (2, 2.5, "RuntimeError: no device")


def _writer(handoff: Handoff, n: int) -> None:
    for k in range(1, n + 1):
        handoff.publish_observation(obs(k))


def test_reads_across_processes_are_never_torn():
    h = Handoff()
    proc = mp.get_context("spawn").Process(target=_writer, args=(h, 200_000))
    proc.start()
    reads = 0
    deadline = time.monotonic() + 20.0
    while proc.is_alive() and time.monotonic() < deadline:
        got = h.latest_observation()
        if got is not None:
            reads += 1
            # Every field was written from the same seq: a torn copy would mix two.
            assert got.capture_time_s == got.seq * 0.5
            assert got.t_cam_hole[0, 3] == pytest.approx(got.seq * 1e-3)
            assert got.t_cam_hole[1, 3] == pytest.approx(-got.seq * 2e-3)
    proc.join(5.0)
    assert reads > 1000
    assert h.latest_observation().seq == 200_000


def test_reading_again_gives_the_same_observation_and_version():
    # How long a read takes (a few µs; the 4 ms loop's budget is ~10 µs) is measured by
    # benchmarks/bench_vision_worker.py (poll), not asserted here: a wall clock is no unit test.
    h = Handoff()
    h.publish_observation(obs(1))
    first, version = h.latest_observation(), h.observation_version()
    for _ in range(100):
        again = h.latest_observation()
        assert again is not None and first is not None and again.seq == first.seq == 1
        assert h.observation_version() == version
