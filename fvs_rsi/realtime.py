"""Optional realtime scheduling: SCHED_FIFO and CPU affinity (root or CAP_SYS_NICE; Linux), and
the lower priority and other cores of background work (the camera worker).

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


# The camera worker's scheduling (measured in benchmarks/bench_background.py): SCHED_IDLE runs
# it only on a core that has nothing else to run, so a packet arriving never waits for a frame's
# detection; SCHED_BATCH at nice 19 is the fallback where SCHED_IDLE is not there.
BACKGROUND_POLICIES = ("idle", "batch")
BACKGROUND_NICE = 19


def background_priority(policy: str = "idle") -> str | None:
    """Put this process below everything else: ``"idle"`` SCHED_IDLE, ``"batch"`` SCHED_BATCH,
    both at nice 19 (nice alone if neither policy can be set). Lowering needs no privilege on
    Linux, but a container's seccomp profile or another OS may refuse it: returns None, or a
    one-line reason for what could not be set (the process then runs as it was)."""
    if policy not in BACKGROUND_POLICIES:
        raise ValueError(f"background policy must be one of {BACKGROUND_POLICIES}, not {policy!r}")
    problems = []
    try:
        os.setpriority(os.PRIO_PROCESS, 0, BACKGROUND_NICE)
    except (OSError, AttributeError) as exc:
        problems.append(f"nice {BACKGROUND_NICE} not set: {exc}")
    name = "SCHED_IDLE" if policy == "idle" else "SCHED_BATCH"
    try:
        os.sched_setscheduler(0, getattr(os, name), os.sched_param(0))
    except (OSError, AttributeError) as exc:
        problems.append(f"{name} not set: {exc}")
    return "; ".join(problems) or None


def background_cpus(service_cpus: list[int]) -> list[int]:
    """The cores for background work (the camera worker): every core this process may use but
    the service's (its ``[rsi] cpu_affinity``; unpinned, the lowest-numbered core is left to it).
    [] where fewer than 2 cores are there: then the worker shares, at its lower priority."""
    try:
        allowed = sorted(os.sched_getaffinity(0))
    except AttributeError:
        return []
    if len(allowed) < 2:
        return []
    others = [cpu for cpu in allowed if cpu not in (service_cpus or allowed[:1])]
    return others
