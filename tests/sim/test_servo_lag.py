"""The servo lag: a dead time of whole cycles, then a first-order lag per axis."""

import math

import pytest

from sim.servo_lag import ServoLag

DT = 0.004


def test_pure_delay_shows_the_command_after_exactly_n_cycles():
    lag = ServoLag(delay_cycles=3, time_constant_s=0.0)
    state = lag.initial((0.0,) * 6)
    seen = []
    for k in range(6):
        state = lag.step(state, (float(k + 1),) * 6, DT)
        seen.append(state.actual[0])
    assert seen == [0.0, 0.0, 0.0, 1.0, 2.0, 3.0]


def test_first_order_lag_reaches_63_percent_after_one_time_constant():
    lag = ServoLag(delay_cycles=0, time_constant_s=0.012)
    state = lag.initial((0.0,) * 6)
    for _ in range(3):  # 3 cycles of 4 ms = one time constant
        state = lag.step(state, (10.0,) * 6, DT)
    assert state.actual[2] == pytest.approx(10.0 * (1.0 - math.exp(-1.0)))


def test_at_rest_nothing_moves():
    lag = ServoLag()
    state = lag.initial((1.0, 2.0, 3.0, 4.0, 5.0, 6.0))
    for _ in range(10):
        state = lag.step(state, (1.0, 2.0, 3.0, 4.0, 5.0, 6.0), DT)
    assert state.actual == (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)


def test_bad_parameters_are_refused():
    with pytest.raises(ValueError):
        ServoLag(delay_cycles=-1)
    with pytest.raises(ValueError):
        ServoLag(time_constant_s=float("nan"))
