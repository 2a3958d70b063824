"""RsiSession: the IPOC sequence (numeric order, duplicates, stale, restarts) and counters."""

from __future__ import annotations

import pytest

from fvs_rsi.protocol.errors import ProtocolError
from fvs_rsi.protocol.messages import RobotFrame
from fvs_rsi.protocol.session import CycleKind, RsiSession, SessionCounters

NEW, DUP, STALE, JUMP = CycleKind.NEW, CycleKind.DUPLICATE, CycleKind.STALE, CycleKind.JUMP


def kinds(session: RsiSession, ipocs: list[str]) -> list[CycleKind]:
    return [session.on_frame(RobotFrame(ipoc=i)) for i in ipocs]


def test_new_duplicate_stale_and_counters() -> None:
    session = RsiSession()
    assert kinds(session, ["100", "104", "104", "100", "108"]) == [NEW, NEW, DUP, STALE, NEW]
    assert (session.packets, session.duplicates, session.stale) == (5, 1, 1)
    assert session.last_ipoc == "108"


def test_ipocs_compare_as_numbers_not_text() -> None:
    # As text "10" < "9"; the robot's counter crossing a power of ten is not a stale packet.
    assert kinds(RsiSession(), ["9", "10", "60", "100"]) == [NEW, NEW, NEW, NEW]
    # Beyond 32 bits, and with leading zeros (same value = duplicate).
    assert kinds(RsiSession(), ["4294967295", "4294967296", "04294967296"]) == [NEW, NEW, DUP]
    assert kinds(RsiSession(), ["999999999999", "1000000000000"]) == [NEW, NEW]


def test_a_large_step_back_confirmed_by_the_next_packet_is_a_restart() -> None:
    session = RsiSession(window=64)
    got = kinds(session, ["500000", "499990", "12", "16", "12", "20"])
    assert got == [NEW, STALE, JUMP, NEW, STALE, NEW]
    assert session.restarts == 1 and session.stale == 2 and session.jumps == 1


def test_a_jump_starts_nothing_and_stalls_nothing() -> None:
    # A first IPOC 400 cycles ahead of the robot's (junk, or a forged packet that came first):
    # the robot's own packets are taken again after one cycle, not stale for 400.
    session = RsiSession()
    got = [session.on_frame(RobotFrame(ipoc=str(1000 + 4 * k)), k * 0.004) for k in range(4)]
    first = RsiSession()
    assert first.on_frame(RobotFrame(ipoc="2600"), 0.0) is NEW
    after = [first.on_frame(RobotFrame(ipoc=str(1000 + 4 * k)), k * 0.004) for k in range(4)]
    assert got == [NEW] * 4 and after == [JUMP, NEW, NEW, NEW]
    assert first.jumps == 1 and first.stale == 0
    # Mid-session, a jump ahead is counted and the sequence goes on where it was.
    assert kinds(session, ["99999", "1016", "1020"]) == [JUMP, NEW, NEW]
    assert session.last_ipoc == "1020" and session.jumps == 1


def test_the_window_grows_with_the_time_elapsed() -> None:
    session = RsiSession(window=64)
    assert session.on_frame(RobotFrame(ipoc="1000"), 0.0) is NEW
    assert not session.plausible_next("1400", 0.2)  # 400 ms-units in 200 ms: too far
    assert session.plausible_next("1200", 0.2)
    assert session.on_frame(RobotFrame(ipoc="1200"), 0.2) is NEW
    assert session.counters.jumps == 0


def test_non_digit_ipocs_are_jumps() -> None:
    assert kinds(RsiSession(), ["7", "a1", "+8", "8"]) == [NEW, JUMP, JUMP, NEW]


def test_parse_errors_are_counted_and_classified_by_their_ipoc() -> None:
    session = RsiSession()
    assert session.on_parse_error(ProtocolError("malformed XML")) is None
    assert session.on_parse_error(ProtocolError("non-finite value", ipoc="20")) is NEW
    assert session.on_frame(RobotFrame(ipoc="20")) is DUP
    assert session.on_parse_error(ProtocolError("non-finite value", ipoc="16")) is STALE
    assert (session.packets, session.parse_errors, session.duplicates) == (4, 3, 1)


def test_delay_tracking() -> None:
    session = RsiSession()
    for ipoc, delay in [("1", None), ("2", 3), ("3", 3), ("4", 5), ("5", 2), ("6", 4)]:
        session.on_frame(RobotFrame(ipoc=ipoc, delay=delay))
    assert session.last_delay == 4
    assert session.max_delay == 5
    assert session.delay_rises == 2  # 3 -> 5 and 2 -> 4


def test_counters_snapshot_is_frozen_and_current() -> None:
    session = RsiSession()
    session.on_frame(RobotFrame(ipoc="7", delay=1))
    snapshot = session.counters
    assert snapshot == SessionCounters(
        packets=1, duplicates=0, stale=0, parse_errors=0, restarts=0,
        last_ipoc="7", last_delay=1, max_delay=1, delay_rises=0,
    )  # fmt: skip
    session.on_frame(RobotFrame(ipoc="8", delay=0))
    assert snapshot.packets == 1 and session.counters.packets == 2
    with pytest.raises(AttributeError):
        snapshot.packets = 5  # type: ignore[misc]


def test_window_must_be_positive() -> None:
    with pytest.raises(ValueError):
        RsiSession(window=0)


def test_skipped_ipocs_are_counted_as_missed_cycles() -> None:
    session = RsiSession()
    # Step 4 learnt from the first pair; 112 -> 120 skips one cycle, 120 -> 136 three; a
    # reordered straggler (116) is stale, not a missed cycle found again.
    kinds(session, ["100", "104", "108", "112", "120", "116", "136", "136"])
    assert session.missed == 4 and session.stale == 1 and session.counters.missed == 4
    # A first pair that straddles a loss teaches 8; the next true step corrects it.
    late_start = RsiSession()
    kinds(late_start, ["4", "12", "16", "24"])
    assert late_start.missed == 1
    # A jump ahead beyond the window is another sequence, not lost packets.
    jump = RsiSession(window=64)
    kinds(jump, ["100", "104", "5000104", "5000108"])
    assert jump.missed == 0 and jump.restarts == 1


def test_new_sequence_forgets_the_ipocs_and_keeps_the_counts() -> None:
    session = RsiSession()
    kinds(session, ["1000200", "1000204", "1000204"])
    session.on_frame(RobotFrame(ipoc="1000208", delay=3))
    session.new_sequence()
    # The next RSI session counts from a lower IPOC: new, not stale;
    # and its Delay is not compared with the old session's.
    assert kinds(session, ["1000000"]) == [NEW]
    session.on_frame(RobotFrame(ipoc="1000004", delay=1))
    assert session.delay_rises == 0 and session.missed == 0
    assert (session.packets, session.duplicates, session.stale) == (6, 1, 0)
