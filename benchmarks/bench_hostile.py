"""How fast each hostile datagram is refused by parse_rob (the tables of tests/protocol/samples.py).

The requirement is "well under 1 ms" each (a refused packet still gets its zero answer within
the 4 ms cycle); an entity expansion or a network fetch would take orders of magnitude more.
Median of --repeats calls each, in microseconds.

Run: PYTHONPATH=. python benchmarks/bench_hostile.py [--repeats 101]
"""

from __future__ import annotations

import argparse
import contextlib
import statistics
import time

from fvs_rsi.protocol.errors import ProtocolError
from fvs_rsi.protocol.rob import parse_rob
from tests.protocol.samples import HOSTILE  # the repository root on PYTHONPATH


def refusal_us(payload: bytes, max_datagram: int, repeats: int) -> float:
    durations_s = []
    for _ in range(repeats):
        start = time.perf_counter()
        with contextlib.suppress(ProtocolError):
            parse_rob(payload, max_datagram=max_datagram)
        durations_s.append(time.perf_counter() - start)
    return statistics.median(durations_s) * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=101)
    args = parser.parse_args()
    worst = 0.0
    for name, (payload, max_datagram, _) in HOSTILE.items():
        us = refusal_us(payload, max_datagram, args.repeats)
        worst = max(worst, us)
        print(f"{name:28}{us:10.1f} us")
    print(f"{'slowest':28}{worst:10.1f} us  ({'within' if worst < 1000 else 'OVER'} 1 ms)")


if __name__ == "__main__":
    main()
