"""The timing ring: what it keeps, how it wraps, and what it blames a late packet on."""

import csv
from pathlib import Path

import pytest

from fvs_rsi.service.cycle_timing import CycleTiming, spans_path

MS = 1_000_000  # ns


def feed(timing: CycleTiming, received_ms: list[float]) -> None:
    for r in received_ms:
        t = int(r * MS)
        timing.note(t, t + 10_000, t + 60_000, t + 80_000, t + 90_000)


def test_the_ring_keeps_the_newest_packets_in_order() -> None:
    timing = CycleTiming(capacity=4)
    feed(timing, [4.0 * k for k in range(10)])
    assert timing.packets == 10
    assert [row[0] for row in timing.rows()] == [6, 7, 8, 9]
    assert timing.rows()[0][1] == 24 * MS


def test_a_late_packet_is_blamed_on_what_overlapped_its_wait(tmp_path: Path) -> None:
    timing = CycleTiming(cycle_s=0.004)
    feed(timing, [0.0, 4.0, 8.0, 30.0, 34.0, 60.0, 64.0])
    timing.span("gc", int(10 * MS), int(25 * MS))  # between 8 and 30 ms: that wait
    timing.span("summary", int(40 * MS), int(41 * MS))  # in the wait from 34 to 60 ms
    late = timing.dump(tmp_path / "t.csv")
    rows = list(csv.DictReader((tmp_path / "t.csv").open()))
    assert rows[3]["cause"] == "gc" and float(rows[3]["gap_us"]) == 22_000.0
    assert rows[5]["cause"] == "summary"
    assert [r["cause"] for r in rows if r["cause"]] == ["gc", "summary"]
    assert late == {"gc": 1, "summary": 1}
    spans = list(csv.DictReader(spans_path(tmp_path / "t.csv").open()))
    assert [(r["kind"], r["start_us"], r["duration_us"]) for r in spans] == [
        ("gc", "10000.0", "15000.0"),
        ("summary", "40000.0", "1000.0"),
    ]
    assert rows[1]["core_us"] == "50.0" and rows[1]["done_us"] == "90.0"


def test_a_late_packet_with_nothing_else_running_is_the_loops(tmp_path: Path) -> None:
    timing = CycleTiming()
    feed(timing, [0.0, 4.0, 20.0])
    with timing.timed("flush"):
        pass  # now, long after: overlaps no wait
    assert timing.dump(tmp_path / "t.csv") == {"loop": 1}


def test_an_empty_ring_dumps_a_header_only(tmp_path: Path) -> None:
    assert CycleTiming().dump(tmp_path / "t.csv") == {}
    assert (tmp_path / "t.csv").read_text().startswith("packet,received_us")


def test_a_ring_without_room_is_refused() -> None:
    with pytest.raises(ValueError, match="at least one"):
        CycleTiming(capacity=0)


def test_the_telemetry_pump_is_a_span_kind_of_its_own(tmp_path: Path) -> None:
    timing = CycleTiming(cycle_s=0.004)
    feed(timing, [0.0, 4.0, 11.0])
    timing.span("pump", int(5 * MS), int(8 * MS))
    assert timing.dump(tmp_path / "t.csv") == {"pump": 1}
