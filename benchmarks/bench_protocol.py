"""Parse + build of one compact RSI packet: p50/p99 of parse_rob, build_sen and both.

The packet is the first compact sample of the RSI reference notes (shared/reference/rsi.md):
RIst, AIPos, EIPos, Delay and IPOC in 319 bytes. A bare ``lxml.etree.fromstring`` of the same
bytes is measured in the same run, so the figures can be read against what the XML library
alone costs on this machine. Each sample times a batch of calls (timer resolution and call
overhead would otherwise dominate a ~10 us operation) and keeps the per-call mean of that
batch; p50/p99 are over the batches. gc is frozen first, as the service does at start-up.

Run: python benchmarks/bench_protocol.py [--batches 2000] [--batch 20]
Target (issue 2): median parse + build <= 25 us.
"""

from __future__ import annotations

import argparse
import gc
import statistics
import time
from collections.abc import Callable

from lxml import etree

from fvs_rsi.protocol.messages import CartesianPose, SensorAnswer
from fvs_rsi.protocol.rob import parse_rob
from fvs_rsi.protocol.sen import build_sen

PACKET = (
    b'<Rob Type="KUKA"><RIst X="5.32000" Y="6.4" Z="111.30000" A="12.20000" B="0.00000"'
    b' C="12.50000"/><AIPos A1="8.2" A2="3.3" A3="111.67" A4="12.22220" A5="-35.20000"'
    b' A6="-12.50000"/><EIPos E1="1000.00000" E2="2000.00000" E3="3000.00000" E4="4000.00000"'
    b' E5="5000.00000" E6="6000.00000"/><Delay D="11"/><IPOC>357</IPOC></Rob>'
)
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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, default=2000)
    parser.add_argument("--batch", type=int, default=20)
    args = parser.parse_args()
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


if __name__ == "__main__":
    main()
