"""Waiting for an absolute send deadline from inside an asyncio loop, to tens of microseconds.

The loop's own timers are too coarse for a 4 ms clock (libuv, hence uvloop, counts timers in
whole milliseconds, and a busy machine wakes a sleeper late), so the wait has three stages:
1. `coarse_wait`: the loop sleeps until `coarse_margin_s` before the deadline; everything else
   on the loop runs meanwhile (answers are read by the loop's reader callback);
2. `fine_wait`, blocking: select() on the socket, with microsecond timeouts, until `spin_s`
   before the deadline, handling each answer as it arrives;
3. then a busy spin on perf_counter, polling the socket, up to the deadline itself.
Deadlines are absolute (t0 + k·cycle), so a late wake-up never shifts the following sends.
"""

from __future__ import annotations

import asyncio
import select
from collections.abc import Callable
from time import perf_counter


async def coarse_wait(target_s: float, margin_s: float) -> None:
    """Sleep on the loop until about margin_s before target_s (perf_counter seconds). Yields to
    the loop even when already past that point, so that a robot catching up after a stall
    still lets the loop's other callbacks (an in-process sensor) run between its sends."""
    await asyncio.sleep(max(0.0, target_s - margin_s - perf_counter()))


def fine_wait(target_s: float, fd: int, poll: Callable[[], None], spin_s: float) -> float:
    """Block until perf_counter() >= target_s, calling poll() whenever fd may be readable;
    returns the time reached (the moment to send at). poll() runs at least once, so an answer
    already waiting is read even when this robot woke up after its own deadline: it did arrive
    before the (late) next send."""
    readers = [fd]
    poll()
    while True:
        now = perf_counter()
        remaining = target_s - now
        if remaining <= 0.0:
            return now
        if remaining > spin_s:
            ready, _, _ = select.select(readers, (), (), remaining - spin_s)
            if ready:
                poll()
        else:
            poll()
