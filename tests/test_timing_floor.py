"""The late-cycle floor timing tests allow: 1 % of the run, at least one VM stall's worth."""

from tests.timing_floor import STALL_LATE_CYCLES, late_cycles_floor


def test_the_floor_scales_with_the_runs_length() -> None:
    assert late_cycles_floor(2500) == 25  # the closed-loop test's 10 s
    assert late_cycles_floor(15_000) == 150  # a minute
    assert late_cycles_floor(10_001) == 101  # rounded up


def test_a_short_run_still_allows_one_stall() -> None:
    assert late_cycles_floor(100) == STALL_LATE_CYCLES == late_cycles_floor(0)
