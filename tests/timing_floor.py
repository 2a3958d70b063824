"""What this VM alone costs a 4 ms RSI loop, measured, so that timing tests allow that and no more.

`python benchmarks/bench_service.py` (SCHED_FIFO, 15,000 cycles a run): the bare uvloop echo,
which does nothing but answer, was late 0–13 times a run, with maxima of 4.7–20 ms — the VM
stalls a few times a minute for up to ~20–30 ms, and each stall makes up to 5–7 consecutive
cycles late at once. A test of a few thousand cycles can meet one such stall: it may be late up
to LATE_CYCLES_FLOOR times. A service that is slow or blocks is late hundreds of times (without
SCHED_FIFO on a loaded machine: 332 in 2,500).
"""

LATE_CYCLES_FLOOR = 10
