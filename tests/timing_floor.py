"""What this VM alone costs a 4 ms RSI loop, measured, so that timing tests allow that and no more.

`python benchmarks/bench_service.py` (SCHED_FIFO, 15,000 cycles a run): the bare uvloop echo,
which does nothing but answer, was late 0–13 times a run, with maxima of 4.7–20 ms. In a CI run
of the closed-loop test the emulator's own send clock stalled 48.8 ms once (send jitter max),
which alone made 12 consecutive cycles late. The VM stalls a few times a minute for up to ~50 ms;
a test of a few thousand cycles can meet one or two such stalls: it may be late up to
LATE_CYCLES_FLOOR times (1 % of 2,500). A service that is slow or blocks is late hundreds of
times (without SCHED_FIFO on a loaded machine: 332 in 2,500; a blocking one: all of them).
"""

LATE_CYCLES_FLOOR = 25
