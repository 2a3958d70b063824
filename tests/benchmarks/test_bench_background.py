"""benchmarks/bench_background.py's load (busy loops at nice 0, each in a session of its own)
ends with the benchmark, however it ends: left behind, each would take a core for ever."""

from __future__ import annotations

import sys
import time
from multiprocessing.connection import Connection
from pathlib import Path

from tests.helpers import survivors_of_a_killed_parent, tell_pids


def _benchmark_with_load(conn: Connection) -> None:
    sys.path.insert(0, str(Path(__file__).parents[2] / "benchmarks"))
    from bench_background import start_load

    load = start_load(2)
    time.sleep(2.0)  # the loops' interpreters up and spinning
    tell_pids(conn, [proc.pid for proc in load])


def test_a_killed_benchmark_takes_its_busy_loops_with_it() -> None:
    assert survivors_of_a_killed_parent(_benchmark_with_load) == set()
