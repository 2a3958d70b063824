"""Background priority and cores (realtime.py), in a child process: lowering is one-way."""

import os
import subprocess
import sys

import pytest

from fvs_rsi.realtime import background_cpus, background_priority

CHILD = """
import os, sys
from fvs_rsi.realtime import background_priority
problem = background_priority(sys.argv[1], int(sys.argv[2]))
print(problem, os.sched_getscheduler(0), os.getpriority(os.PRIO_PROCESS, 0))
"""


@pytest.mark.parametrize(
    ("policy", "nice", "wanted", "wanted_nice"),
    [
        ("idle", 3, os.SCHED_IDLE, 19),  # SCHED_IDLE is always at the bottom: nice 19
        ("batch", 19, os.SCHED_BATCH, 19),
        ("other", 10, os.SCHED_OTHER, 10),
        ("other", 0, os.SCHED_OTHER, 0),
    ],
)
def test_background_priority_sets_the_policy_and_nice(
    policy: str, nice: int, wanted: int, wanted_nice: int
) -> None:
    out = subprocess.run(
        [sys.executable, "-c", CHILD, policy, str(nice)], capture_output=True, text=True, check=True
    ).stdout.split()
    assert out == ["None", str(wanted), str(wanted_nice)]


def test_background_priority_never_raises_a_process_above_its_nice() -> None:
    # A service started under `nice 15` keeps its worker at 15, not at a "lower" 10.
    out = subprocess.run(
        ["nice", "-n", "15", sys.executable, "-c", CHILD, "other", "10"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()
    assert out == ["None", str(os.SCHED_OTHER), "15"]


@pytest.mark.parametrize(("policy", "nice"), [("fifo", 19), ("other", -1), ("other", 20)])
def test_a_bad_policy_or_nice_is_refused_before_anything_changes(policy: str, nice: int) -> None:
    before = os.getpriority(os.PRIO_PROCESS, 0)
    with pytest.raises(ValueError, match="idle" if policy == "fifo" else "0..19"):
        background_priority(policy, nice)
    assert os.getpriority(os.PRIO_PROCESS, 0) == before


def test_background_cpus_leave_the_service_its_cores() -> None:
    allowed = sorted(os.sched_getaffinity(0))
    if len(allowed) < 2:
        assert background_cpus([]) == []
        return
    assert background_cpus([]) == allowed[1:]  # unpinned: the lowest core is the service's
    assert background_cpus([allowed[-1]]) == allowed[:-1]
    assert background_cpus(allowed) == []  # nothing left: the worker shares, lowered
