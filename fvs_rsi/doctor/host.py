"""The PC under the 4 ms loop: realtime permission, CPUs, frequency governor, clock source."""

from __future__ import annotations

import os
import resource
import time
from pathlib import Path

from fvs_rsi.config import RsiConfig
from fvs_rsi.doctor.result import Check
from fvs_rsi.files import FileRefused, read_bounded
from fvs_rsi.service.keep_warm import keep_warm_wanted

_CPU = Path("/sys/devices/system/cpu")
_CLOCKSOURCE = Path("/sys/devices/system/clocksource/clocksource0/current_clocksource")
GOOD_CLOCKSOURCES = ("tsc", "kvm-clock", "arch_sys_counter")  # read without a slow bus access


def _read_sys(path: Path) -> str | None:
    try:
        return read_bounded(path, 4096).decode("ascii", "replace").strip()
    except FileRefused:
        return None


def check_realtime(rsi: RsiConfig) -> Check:
    """May this process get SCHED_FIFO at [rsi] realtime_priority? (root, or RLIMIT_RTPRIO)"""
    soft, _ = resource.getrlimit(resource.RLIMIT_RTPRIO)
    wanted = rsi.realtime_priority
    allowed = _try_fifo(max(wanted, 1))
    limit = "unlimited" if soft == resource.RLIM_INFINITY else str(soft)
    detail = (
        f"SCHED_FIFO {'permitted' if allowed else 'not permitted'} (tried; rtprio limit {limit}"
    )
    detail += ", root)" if os.geteuid() == 0 else ")"
    _, warm = keep_warm_wanted(rsi, allowed and wanted > 0, len(os.sched_getaffinity(0)))
    detail += f"; keep-warm {warm}"
    if wanted == 0:
        return Check(
            "realtime",
            "warn",
            detail + "; [rsi] realtime_priority = 0: the loop runs unprioritised",
            "set [rsi] realtime_priority (e.g. 80) and allow it (limits.conf rtprio)",
        )
    if not allowed:
        return Check(
            "realtime",
            "fail",
            detail + f"; [rsi] realtime_priority = {wanted} will be refused",
            f"add '<user> - rtprio {wanted}' to /etc/security/limits.conf (or run with "
            "CAP_SYS_NICE; in Docker: --cap-add SYS_NICE --ulimit rtprio=99)",
        )
    return Check("realtime", "ok", detail + f"; priority {wanted}")


def _try_fifo(priority: int) -> bool:
    """Ask for SCHED_FIFO at ``priority`` and give it back at once: the real answer, whatever
    rlimits, capabilities or a container's seccomp policy say."""
    before = os.sched_getscheduler(0), os.sched_getparam(0)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, OSError):
        return False
    os.sched_setscheduler(0, before[0], before[1])
    return True


def check_cpus(rsi: RsiConfig) -> Check:
    count = os.cpu_count() or 1
    mine = sorted(os.sched_getaffinity(0))
    governors = {
        g
        for cpu in mine
        if (g := _read_sys(_CPU / f"cpu{cpu}" / "cpufreq" / "scaling_governor")) is not None
    }
    governor = ", ".join(sorted(governors)) if governors else "not exposed (VM or no cpufreq)"
    detail = f"{count} CPUs, this process on {mine}; governor {governor}"
    missing = [c for c in rsi.cpu_affinity if c >= count]
    if missing:
        return Check("cpus", "fail", detail, f"[rsi] cpu_affinity names CPUs {missing} absent here")
    if governors - {"performance"}:
        return Check(
            "cpus",
            "warn",
            detail,
            "cpupower frequency-set -g performance (a ramping clock lengthens answer times)",
        )
    return Check("cpus", "ok", detail)


def check_clock() -> Check:
    source = _read_sys(_CLOCKSOURCE) or "unknown"
    n = 20000
    t0 = time.perf_counter_ns()
    for _ in range(n):
        time.monotonic()
    cost_ns = (time.perf_counter_ns() - t0) / n
    detail = f"clocksource {source}, time.monotonic() costs {cost_ns:.0f} ns"
    if source not in GOOD_CLOCKSOURCES:
        return Check(
            "clock",
            "warn",
            detail,
            "a slow clocksource (hpet, acpi_pm) costs microseconds per read: check the BIOS / "
            "kernel tsc=reliable",
        )
    return Check("clock", "ok", detail)
