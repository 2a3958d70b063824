"""What this VM alone costs a 4 ms RSI loop, measured, so that timing tests allow that and no more.

`python benchmarks/bench_service.py` (SCHED_FIFO, 15,000 cycles a run): the bare uvloop echo,
which does nothing but answer, was late 0–13 times a run, with maxima of 4.7–20 ms. In a CI run
of the closed-loop test the emulator's own send clock stalled 48.8 ms once (send jitter max),
which alone made 12 consecutive cycles late. The VM stalls a few times a minute for up to ~50 ms;
a test of a few thousand cycles can meet one or two such stalls: it may be late 1 % of its
cycles (25 of 2,500), and never fewer than one stall's worth, whatever its length
(``late_cycles_floor``). A service that is slow or blocks is late hundreds of times (without
SCHED_FIFO on a loaded machine: 332 in 2,500; a blocking one: all of them).
"""

import math

STALL_LATE_CYCLES = 13  # one ~50 ms stall of the VM: the 12 cycles it spans and the next
LATE_FRACTION = 0.01  # stalls come a few times a minute: about 1 % of a run's cycles


def late_cycles_floor(cycles: int) -> int:
    """How many of a run's ``cycles`` this VM alone may make late."""
    return max(STALL_LATE_CYCLES, math.ceil(LATE_FRACTION * cycles))
