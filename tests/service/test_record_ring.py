import pytest

from fvs_rsi.service.record_ring import RecordRing


def test_takes_what_was_appended_since_the_last_take_in_order() -> None:
    ring: RecordRing[int] = RecordRing(4)
    for k in range(3):
        ring.append(k)
    assert len(ring) == 3
    assert ring.take() == [0, 1, 2]
    assert ring.take() == []
    ring.append(3)
    assert ring.take() == [3]
    assert ring.dropped == 0


def test_a_reader_that_falls_behind_loses_the_oldest_and_counts_them() -> None:
    ring: RecordRing[int] = RecordRing(4)
    for k in range(10):
        ring.append(k)
    assert len(ring) == 4
    assert ring.take() == [6, 7, 8, 9]
    assert ring.dropped == 6


def test_needs_a_slot() -> None:
    with pytest.raises(ValueError):
        RecordRing(0)
