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


def running_sched_fifo() -> bool:
    """Whether this thread runs at SCHED_FIFO now: set by ``realtime_priority`` or from outside
    (``chrt -f``), the reset-on-fork flag aside."""
    try:
        return os.sched_getscheduler(0) & ~os.SCHED_RESET_ON_FORK == os.SCHED_FIFO
    except (OSError, AttributeError):
        return False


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


# The camera worker's scheduling, [vision] worker_policy / worker_nice (measured in
# benchmarks/bench_background.py, docs/service.md). "idle" (SCHED_IDLE) runs it only on a core
# that has nothing else to run: right on a quiet machine, but beside two busy programs at nice 0
# it made 2-3 fps of 90 here, the hole pose goes stale and the servo stops. "other" at a nice
# level in a session of its own (own_session) leaves it a share of the other core(s) under load,
# but where the kernel groups by session it is then the service's equal: on a quiet machine at
# the default scheduler the service's answer p99 went from 0.5 to 3.0 ms (docs/service.md), so
# it is the choice for a loaded host with a SCHED_FIFO service, not the default; "batch" is
# SCHED_BATCH (no wake-up preemption) at that nice level.
BACKGROUND_POLICIES = ("idle", "batch", "other")
BACKGROUND_NICE = 19  # the lowest CFS weight: what "idle" falls back to where it is refused


def background_priority(policy: str = "idle", nice: int = BACKGROUND_NICE) -> str | None:
    """Put this process below the service: ``"idle"`` SCHED_IDLE (at nice 19), ``"batch"``
    SCHED_BATCH or ``"other"`` SCHED_OTHER at ``nice`` (0..19: only ever lowered; nice alone if
    the policy cannot be set). Lowering needs no privilege on Linux, but a container's seccomp
    profile or another OS may refuse it: returns None, or a one-line reason for what could not
    be set (the process then runs as it was)."""
    if policy not in BACKGROUND_POLICIES:
        raise ValueError(f"background policy must be one of {BACKGROUND_POLICIES}, not {policy!r}")
    if not 0 <= nice <= BACKGROUND_NICE:
        raise ValueError(f"background nice must be 0..{BACKGROUND_NICE}, not {nice!r}")
    if policy == "idle":
        nice = BACKGROUND_NICE
    problems = []
    try:
        # Never raise it above where it is (a service started under `nice` stays above it).
        if os.getpriority(os.PRIO_PROCESS, 0) < nice:
            os.setpriority(os.PRIO_PROCESS, 0, nice)
    except (OSError, AttributeError) as exc:
        problems.append(f"nice {nice} not set: {exc}")
    name = {"idle": "SCHED_IDLE", "batch": "SCHED_BATCH", "other": "SCHED_OTHER"}[policy]
    try:
        os.sched_setscheduler(0, getattr(os, name), os.sched_param(0))
    except (OSError, AttributeError) as exc:
        problems.append(f"{name} not set: {exc}")
    return "; ".join(problems) or None


def own_session() -> str | None:
    """Start a session of its own (setsid). Where the kernel groups CPU time by session
    (autogroup, the default of most Linux desktop and server kernels) a nice level only ranks a
    process against the others of its session, and a session's share of a core is split by
    where its processes run, so a worker in the service's session got 5-18 % of its core at
    nice 19-10 against one busy program of another session, and 2-4 fps of 90 beside two
    (docs/service.md). In a session of its own it is one more program with a program's share
    (43-50 % against one), whatever its nice. None, or why not (one line)."""
    try:
        os.setsid()
    except (OSError, AttributeError) as exc:
        return f"own session not started: {exc}"
    return None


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
