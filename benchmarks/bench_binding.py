"""Per-packet cost of the robot binding (service.binding): ``admit`` then ``claim`` of the
session's robot, as ``datagram_received`` does for every packet; back to back ("hot") and after a
4 ms sleep (as in the service), p50 over 3 runs.

    python benchmarks/bench_binding.py
"""

from __future__ import annotations

import statistics
import time

from fvs_rsi.service.binding import RobotBinding

_ROBOT = ("127.0.0.1", 50000)


def one_run(packets: int, sleep_s: float) -> float:
    """p50 of admit + claim, µs."""
    binding = RobotBinding(["127.0.0.1"], 0.5)
    times_ns = []
    for k in range(packets):
        if sleep_s:
            time.sleep(sleep_s)
        now_s = k * 0.004
        t0 = time.perf_counter_ns()
        binding.admit(_ROBOT, now_s)
        binding.claim(_ROBOT, now_s)
        times_ns.append(time.perf_counter_ns() - t0)
    return statistics.median(times_ns) / 1e3


def main() -> None:
    for name, packets, sleep_s in (("hot", 20000, 0.0), ("cold", 300, 0.004)):
        runs = [one_run(packets, sleep_s) for _ in range(3)]
        print(f"{name:<5} p50 {' / '.join(f'{r:.1f}' for r in runs)} us")


if __name__ == "__main__":
    main()
