"""benchmarks/host_freeze.py's probes (SCHED_FIFO 60 where permitted, one per CPU) end with the
benchmark that started them, however it ends."""

from __future__ import annotations

import sys
import time
from multiprocessing.connection import Connection
from pathlib import Path

from tests.helpers import survivors_of_a_killed_parent, tell_pids


def _benchmark_with_probes(conn: Connection) -> None:
    sys.path.insert(0, str(Path(__file__).parents[2] / "benchmarks"))
    from host_freeze import HostFreezeProbe

    probe = HostFreezeProbe(600.0, priority=0)
    time.sleep(2.0)  # the probes' interpreters up and probing
    tell_pids(conn, [proc.pid for _, proc, _ in probe._procs])


def test_a_killed_benchmark_takes_its_probes_with_it() -> None:
    assert survivors_of_a_killed_parent(_benchmark_with_probes) == set()
