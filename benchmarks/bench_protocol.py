"""Parse + build of RSI packets: p50/p99 of parse_rob, build_sen and both, and of the reading
of each packet style a real robot sends.

The packet is the first compact sample of the RSI reference notes (shared/reference/rsi.md):
RIst, AIPos, EIPos, Delay and IPOC in 319 bytes. A bare ``lxml.etree.fromstring`` of the same
bytes is measured in the same run, so the figures can be read against what the XML library
alone costs on this machine. Then parse_rob_cycle (the service's reading) and parse_rob of the
real styles: the reference's C# print of a KR C4 packet (newlines, MACur, POSMON, DOUTS, DINS)
and the three styles of benchmarks/independent_robot.py (compact; declaration, TYPE=, CRLF and
indentation; six decimals, <DiL> and <Digout .../>). Each sample times a batch of calls
(timer resolution and call overhead would otherwise dominate a ~10 us operation) and keeps the
per-call mean of that batch; p50/p99 are over the batches. gc is frozen first, as the service
does at start-up.

Run: PYTHONPATH=. python benchmarks/bench_protocol.py [--batches 2000] [--batch 20]
Target (issue 2): median parse + build <= 25 us.

    python benchmarks/bench_protocol.py --instructions [--loops 2000]

counts instead, under valgrind's callgrind, the instructions one parse_rob_cycle and one
parse_rob of each style take (runs of N and 3·N calls, differenced; about a minute). The count
does not move with the machine's load, but it is no time: the compact match's count is mostly
memcpy (sre saving the marks of its 39 groups at each optional element), which takes far less
time than its count says. Read it beside the times.
"""

from __future__ import annotations

import argparse
import gc
import re
import statistics
import subprocess
import sys
import time
from collections.abc import Callable

from independent_robot import _STYLES
from lxml import etree

from fvs_rsi.protocol.messages import CartesianPose, SensorAnswer
from fvs_rsi.protocol.rob import parse_rob, parse_rob_cycle
from fvs_rsi.protocol.sen import build_sen
from tests.protocol.samples import KRC4_INDENTED  # the repository root on PYTHONPATH

PACKET = (
    b'<Rob Type="KUKA"><RIst X="5.32000" Y="6.4" Z="111.30000" A="12.20000" B="0.00000"'
    b' C="12.50000"/><AIPos A1="8.2" A2="3.3" A3="111.67" A4="12.22220" A5="-35.20000"'
    b' A6="-12.50000"/><EIPos E1="1000.00000" E2="2000.00000" E3="3000.00000" E4="4000.00000"'
    b' E5="5000.00000" E6="6000.00000"/><Delay D="11"/><IPOC>357</IPOC></Rob>'
)
STYLES = {
    "compact (rsi.md)": PACKET,
    "KR C4 C# print": KRC4_INDENTED,
    **{
        f"client style {k}": style.format(
            1400.1234567, -0.5, 1200.0, 0.1, -0.25, 179.9, 3, 1000004
        ).encode("ascii")
        for k, style in enumerate(_STYLES, 1)
    },
}
CORRECTION = CartesianPose(0.0123, -0.0456, 0.0789, 0.001, -0.002, 0.003)


def _parse() -> None:
    parse_rob(PACKET)


def _build() -> None:
    build_sen(SensorAnswer("357", CORRECTION), "ImFree")


def _both() -> None:
    frame = parse_rob(PACKET)
    build_sen(SensorAnswer(frame.ipoc, CORRECTION), "ImFree")


def _bare_lxml() -> None:
    etree.fromstring(PACKET)


def _measure(fn: Callable[[], None], batches: int, batch: int) -> tuple[float, float]:
    """p50 and p99 in microseconds of the per-call time of ``batches`` batches."""
    for _ in range(batch * 50):  # warm-up: caches, branch predictors, lru_cache
        fn()
    per_call_us = []
    clock = time.perf_counter_ns
    calls = range(batch)
    for _ in range(batches):
        start = clock()
        for _ in calls:
            fn()
        per_call_us.append((clock() - start) / batch / 1000.0)
    per_call_us.sort()
    p50 = statistics.median(per_call_us)
    p99 = per_call_us[min(len(per_call_us) - 1, int(0.99 * len(per_call_us)))]
    return p50, p99


_READERS = {"parse_rob_cycle": parse_rob_cycle, "parse_rob": parse_rob}


def _loop(reader: str, style: str, loops: int) -> None:
    read, packet = _READERS[reader], STYLES[style]
    for _ in range(loops):
        read(packet)


def _instructions(loops: int) -> None:
    """Instructions a call, from callgrind runs of ``loops`` and 3·``loops`` calls."""

    def counted(reader: str, style: str, n: int) -> int:
        run = subprocess.run(
            ["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", sys.executable,
             __file__, "--loop", reader, style, str(n)],
            capture_output=True, text=True, check=True,
        )  # fmt: skip
        return int(re.search(r"Collected : (\d+)", run.stderr).group(1))  # type: ignore[union-attr]

    print(f"{'instructions a call':24}{'parse_rob_cycle':>16}{'parse_rob':>12}")
    for style in STYLES:
        counts = [
            (counted(r, style, 3 * loops) - counted(r, style, loops)) // (2 * loops)
            for r in _READERS
        ]
        print(f"{style:24}{counts[0]:16d}{counts[1]:12d}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, default=2000)
    parser.add_argument("--batch", type=int, default=20)
    parser.add_argument("--instructions", action="store_true", help="callgrind counts instead")
    parser.add_argument("--loops", type=int, default=2000)
    parser.add_argument("--loop", nargs=3, help=argparse.SUPPRESS)  # one counted run
    args = parser.parse_args()
    if args.loop:
        _loop(args.loop[0], args.loop[1], int(args.loop[2]))
        return
    if args.instructions:
        _instructions(args.loops)
        return
    gc.collect()
    gc.freeze()
    print(f"packet: {len(PACKET)} bytes; {args.batches} batches of {args.batch} calls")
    print(f"{'':24}{'p50 us':>10}{'p99 us':>10}")
    for name, fn in (
        ("lxml.etree.fromstring", _bare_lxml),
        ("parse_rob", _parse),
        ("build_sen", _build),
        ("parse_rob + build_sen", _both),
    ):
        p50, p99 = _measure(fn, args.batches, args.batch)
        print(f"{name:24}{p50:10.2f}{p99:10.2f}")
    print(f"\n{'p50 us (p99)':24}{'bytes':>6}{'parse_rob_cycle':>18}{'parse_rob':>18}")
    for style, packet in STYLES.items():
        cells = []
        for read in _READERS.values():
            p50, p99 = _measure(lambda r=read, p=packet: r(p), args.batches, args.batch)  # type: ignore[misc]
            cells.append(f"{p50:9.2f} ({p99:6.2f})")
        print(f"{style:24}{len(packet):6d}{cells[0]:>18}{cells[1]:>18}")


if __name__ == "__main__":
    main()
