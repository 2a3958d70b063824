"""How long this machine itself stops: a probe per CPU that only sleeps 0.5 ms at a time.

Why: on this VM (2 vCPUs) a loop answering every 4 ms now and then sees its next packet 8-12 ms
late. The service's timing dump (``serve --timing-dump``) cannot say whether it was held up or
the whole VM was descheduled by its host. This probe can: at a SCHED_FIFO priority above every
process of the benchmark, pinned to one CPU, it wakes every 0.5 ms and does nothing else, so a
wake-up more than FREEZE_S after the previous one is time that CPU ran nothing of ours at all
(aligned with the dumps, every answer stall > 6 ms seen here fell inside one; README "Realtime").

    python benchmarks/host_freeze.py --seconds 20 [--out freezes.json] [--priority 60]

Prints (and writes) per CPU: the freezes (count, longest, total ms) and each one's start and
length (time.monotonic, s), to compare with a timing dump.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import time
from multiprocessing.connection import Connection

from fvs_rsi.child_lifetime import die_with_parent, exit_on_sigterm

FREEZE_S = 0.003  # over 6 wake-ups missed in a row
_SLEEP_S = 0.0005


def probe(cpu: int, seconds: float, priority: int) -> list[tuple[float, float]]:
    """(start, length) of each freeze of ``cpu`` over ``seconds``, s."""
    with_priority = priority > 0
    try:
        os.sched_setaffinity(0, [cpu])
        if with_priority:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except OSError:
        pass  # without them the probe still runs: freezes then include our own load
    freezes = []
    prev = time.monotonic()
    end = prev + seconds
    while prev < end:
        time.sleep(_SLEEP_S)
        now = time.monotonic()
        if now - prev > FREEZE_S:
            freezes.append((prev, now - prev))
        prev = now
    return freezes


def _child(conn: Connection, cpu: int, seconds: float, priority: int) -> None:
    die_with_parent()  # a probe at SCHED_FIFO 60 left running would take its CPU from others
    conn.send(probe(cpu, seconds, priority))


class HostFreezeProbe:
    """One probe process per CPU for ``seconds``; ``result()`` waits for them."""

    def __init__(self, seconds: float, priority: int = 60) -> None:
        ctx = mp.get_context("spawn")
        self._procs = []
        for cpu in sorted(os.sched_getaffinity(0)):
            parent, child = ctx.Pipe(duplex=False)
            proc = ctx.Process(target=_child, args=(child, cpu, seconds, priority), daemon=True)
            proc.start()
            self._procs.append((cpu, proc, parent))

    def result(self) -> dict[int, list[tuple[float, float]]]:
        out = {}
        for cpu, proc, conn in self._procs:
            out[cpu] = conn.recv() if conn.poll(60.0) else []
            proc.join(5.0)
        return out


def summary(freezes: dict[int, list[tuple[float, float]]]) -> dict:
    """Count, longest and total (ms) over all CPUs."""
    lengths = [length for f in freezes.values() for _, length in f]
    return {
        "count": len(lengths),
        "longest_ms": round(max(lengths, default=0.0) * 1e3, 1),
        "total_ms": round(sum(lengths) * 1e3, 1),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--priority", type=int, default=60, help="SCHED_FIFO; 0 = none")
    parser.add_argument("--out", help="write every freeze here (JSON)")
    args = parser.parse_args()
    if args.seconds <= 0:
        parser.error("--seconds > 0")
    exit_on_sigterm()
    freezes = HostFreezeProbe(args.seconds, args.priority).result()
    for cpu, f in freezes.items():
        print(f"cpu {cpu}: {summary({cpu: f})}")
    if args.out:
        with open(args.out, "w") as out:
            json.dump({str(cpu): f for cpu, f in freezes.items()}, out)


if __name__ == "__main__":
    main()
