"""The telemetry publisher's pump under ``serve --timing-dump``: its time on the loop's thread
is a span, so a packet it held up is blamed on it, not on "loop" (the machine)."""

from __future__ import annotations

from pathlib import Path

from fvs_rsi.config import TelemetryConfig
from fvs_rsi.service.app import scene_spec
from fvs_rsi.service.cycle_timing import CycleTiming
from fvs_rsi.service.publisher import TelemetryPublisher
from tests.helpers import paper_settings

MS = 1_000_000  # ns


def test_a_packet_held_up_by_the_pump_is_blamed_on_it(tmp_path: Path) -> None:
    publisher = TelemetryPublisher(TelemetryConfig(), scene_spec(paper_settings()), None, False)
    timing = CycleTiming(cycle_s=0.004)
    publisher.timing = timing
    try:
        publisher._safe_pump()  # what the answer listener schedules with call_soon
    finally:
        publisher.close()
    (kind, start_ns, end_ns), *_ = timing.spans()
    assert kind == "pump" and end_ns >= start_ns
    # A packet whose wait overlapped the pump: blamed on it.
    for received_ns in (start_ns - 4 * MS, end_ns + 4 * MS):
        timing.note(received_ns, received_ns, received_ns, received_ns, received_ns)
    assert timing.dump(tmp_path / "t.csv") == {"pump": 1}
