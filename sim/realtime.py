"""Optional SCHED_FIFO for the emulator's thread (root or CAP_SYS_NICE; Linux).

SCHED_RESET_ON_FORK makes threads and processes started later come back as SCHED_OTHER.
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
