"""Where a closed loop's late answers went: the timing dump beside the host-freeze probe.

One closed loop of the service with the synthetic camera against the bundled emulator (the
service at SCHED_FIFO ``--realtime-priority``, the emulator 10 above it, as bench_service runs
them), with the service's per-packet timing ring (service/cycle_timing.py, ``serve
--timing-dump``) and host_freeze.py's probe on every CPU (SCHED_FIFO 60). Each packet the
service took more than 1.5 cycles after the one before (a late answer for the robot) and each
one answered more than 1 ms after it came (slow inside) is set beside what overlapped it: our
own spans (a garbage collection, the once-a-second summary, a telemetry flush) and the freezes
of the probe (the CPU ran nothing of ours, nor anything below FIFO 60). Printed per loop: the
emulator's late count, longest run and round trip, then the counts and the longest of each kind.

    python benchmarks/bench_stalls.py [--seconds 20] [--runs 3] [--fps 90] [--realtime-priority 10]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import uvloop
from bench_background import emulator_loop
from bench_service import _read_summary
from host_freeze import HostFreezeProbe

from fvs_rsi.logs import configure_logging
from fvs_rsi.service.app import make_service
from fvs_rsi.service.bundled import demo_settings
from fvs_rsi.service.runner import Service

_SLOW_NS = 1_000_000

Interval = tuple[float, float]  # s, time.monotonic (perf_counter is the same clock on Linux)


def overlapping(intervals: list[Interval], start_s: float, end_s: float) -> list[float]:
    """The lengths (ms) of the intervals that overlap [start_s, end_s]."""
    return [round((b - a) * 1e3, 1) for a, b in intervals if a < end_s and b > start_s]


async def closed_loop(fps: int, seconds: float, priority: int, out: Path) -> None:
    settings = demo_settings(fps=fps, realtime_priority=priority)
    service = make_service(settings, None, with_vision=True, timing_dump=out / "timing.csv")
    probes: list[HostFreezeProbe] = []

    async def probe(_service: Service, _start: tuple[float, ...]) -> None:
        probes.append(HostFreezeProbe(seconds + 2.0))

    async def nothing(_service: Service, _start: tuple[float, ...]) -> None:
        return None

    await emulator_loop(service, seconds, out, priority + 10 if priority else 0, probe, nothing)
    assert service.timing is not None
    freezes = [(a, a + n) for f in probes[0].result().values() for a, n in f]
    timing = service.timing
    ours = [(a / 1e9, b / 1e9, kind) for kind, a, b in timing.spans()]
    late_ns = timing.late_threshold_ns()
    gaps, slow, prev = [], [], None
    for _, received, _polled, _computed, sent, _done in timing.rows():
        if prev is not None and received - prev > late_ns:
            a, b = prev / 1e9, received / 1e9
            kinds = sorted({k for s0, s1, k in ours if s0 < b and s1 > a})
            gaps.append(((received - prev) / 1e6, kinds, overlapping(freezes, a, b)))
        if sent - received > _SLOW_NS:
            a, b = received / 1e9, sent / 1e9
            kinds = sorted({k for s0, s1, k in ours if s0 < b and s1 > a})
            slow.append(((sent - received) / 1e6, kinds, overlapping(freezes, a, b)))
        prev = received
    emu = _read_summary(out)
    rtt = emu.get("rtt_us") or {}
    print(
        f"emulator: late {emu.get('late')} (longest run {emu.get('max_consecutive_late')}),"
        f" p50 {rtt.get('p50')} p99 {rtt.get('p99')} max {rtt.get('max')} us;"
        f" probe freezes {len(freezes)} (longest"
        f" {max((b - a for a, b in freezes), default=0.0) * 1e3:.1f} ms)"
    )
    for name, found in (("taken late", gaps), ("slow inside (> 1 ms)", slow)):
        print(
            f"  {name}: {len(found)}, in a probe freeze {sum(1 for g in found if g[2])},"
            f" with a span of ours {sum(1 for g in found if g[1])}"
        )
        for length_ms, kinds, frozen in sorted(found, reverse=True)[:5]:
            print(f"    {length_ms:6.1f} ms  ours {kinds or '-'}  freezes {frozen or '-'} ms")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--fps", type=int, default=90, choices=(30, 60, 90))
    parser.add_argument("--realtime-priority", type=int, default=10, help="0 = off")
    args = parser.parse_args()
    configure_logging("json", "warning")
    with tempfile.TemporaryDirectory() as tmp:
        for run in range(args.runs):
            out = Path(tmp) / str(run)
            out.mkdir()
            print(f"run {run + 1}:", end=" ", flush=True)
            uvloop.run(closed_loop(args.fps, args.seconds, args.realtime_priority, out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
