"""Background priority and cores (realtime.py), in a child process: lowering is one-way."""

import os
import subprocess
import sys

import pytest

from fvs_rsi.realtime import background_cpus, background_priority

CHILD = """
import os, sys
from fvs_rsi.realtime import background_priority
problem = background_priority(sys.argv[1])
print(problem, os.sched_getscheduler(0), os.getpriority(os.PRIO_PROCESS, 0))
"""


@pytest.mark.parametrize(("policy", "wanted"), [("idle", os.SCHED_IDLE), ("batch", os.SCHED_BATCH)])
def test_background_priority_sets_the_policy_and_nice_19(policy: str, wanted: int) -> None:
    out = subprocess.run(
        [sys.executable, "-c", CHILD, policy], capture_output=True, text=True, check=True
    ).stdout.split()
    assert out == ["None", str(wanted), "19"]


def test_an_unknown_policy_is_refused_before_anything_changes() -> None:
    nice = os.getpriority(os.PRIO_PROCESS, 0)
    with pytest.raises(ValueError, match="idle"):
        background_priority("fifo")
    assert os.getpriority(os.PRIO_PROCESS, 0) == nice


def test_background_cpus_leave_the_service_its_cores() -> None:
    allowed = sorted(os.sched_getaffinity(0))
    if len(allowed) < 2:
        assert background_cpus([]) == []
        return
    assert background_cpus([]) == allowed[1:]  # unpinned: the lowest core is the service's
    assert background_cpus([allowed[-1]]) == allowed[:-1]
    assert background_cpus(allowed) == []  # nothing left: the worker shares, lowered
