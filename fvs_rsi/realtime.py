"""Optional realtime scheduling: SCHED_FIFO and CPU affinity (root or CAP_SYS_NICE; Linux).

SCHED_RESET_ON_FORK makes threads and processes started later (the camera worker restarted
after a crash, a subprocess) come back as SCHED_OTHER. Both settings are undone when the block
ends, so a process that served (a test run, the demo) is left as it was.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def realtime_priority(priority: int) -> Iterator[str | None]:
    """Run the block at SCHED_FIFO `priority` (0: leave the scheduler alone). Yields None, or
    a one-line reason why the priority could not be set (the block then runs as before)."""
    if priority <= 0:
        yield None
        return
    try:
        before = os.sched_getscheduler(0), os.sched_getparam(0)
        os.sched_setscheduler(0, os.SCHED_FIFO | os.SCHED_RESET_ON_FORK, os.sched_param(priority))
    except (OSError, AttributeError) as exc:
        yield f"SCHED_FIFO {priority} not set: {exc}"
        return
    try:
        yield None
    finally:
        os.sched_setscheduler(0, before[0], before[1])


@contextmanager
def cpu_affinity(cpus: list[int]) -> Iterator[str | None]:
    """Run the block on the given CPUs ([]: leave the affinity alone); yields None or why not."""
    if not cpus:
        yield None
        return
    try:
        before = os.sched_getaffinity(0)
        os.sched_setaffinity(0, cpus)
    except (OSError, ValueError, AttributeError) as exc:
        yield f"CPU affinity {cpus} not set: {exc}"
        return
    try:
        yield None
    finally:
        os.sched_setaffinity(0, before)
