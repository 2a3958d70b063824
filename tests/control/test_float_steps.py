"""The supervisor's ramps and the smoother on float 3-tuples against the numpy arithmetic they
replaced (the formulas of their docstrings on numpy vectors), to 1e-12, over random steps."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from fvs_rsi.control.smoothing import StepSmoother
from fvs_rsi.control.supervisor import Supervisor

CYCLE_S = 0.004
DV_M = 0.5 * CYCLE_S**2
DW_RAD = math.radians(400.0) * CYCLE_S**2

steps = st.tuples(*[st.floats(-3e-4, 3e-4)] * 3)
turns = st.tuples(*[st.floats(-0.003, 0.003)] * 3)
cycles = st.lists(st.tuples(st.booleans(), steps, turns), min_size=1, max_size=60)


def close(a: object, b: object) -> bool:
    return bool(np.abs(np.asarray(a) - np.asarray(b)).max() <= 1e-12 * (1.0 + np.abs(b).max()))


def ramped(last: np.ndarray, wanted: np.ndarray, growth: float) -> np.ndarray:
    cap = np.linalg.norm(last) + growth
    n = np.linalg.norm(wanted)
    return wanted if n <= cap else wanted * (cap / n)


def shrunk(last: np.ndarray, decrement: float) -> np.ndarray:
    n = np.linalg.norm(last)
    return np.zeros(3) if n <= decrement else last * ((n - decrement) / n)


@settings(max_examples=300, deadline=None)
@given(cycles)
def test_supervisor_ramps_as_on_numpy(seq) -> None:
    sup = Supervisor(CYCLE_S, 0.5, 400.0, stop_cycles=5)
    last_t, last_r = np.zeros(3), np.zeros(3)
    for trusted, dp, dr in seq:
        d = sup.decide(dp, dr, None if trusted else "doubt")
        if trusted:
            last_t = ramped(last_t, np.array(dp), DV_M)
            last_r = ramped(last_r, np.array(dr), DW_RAD)
        else:
            last_t, last_r = shrunk(last_t, DV_M), shrunk(last_r, DW_RAD)
        assert type(d.dp) is tuple and type(d.drot) is tuple
        assert close(d.dp, last_t) and close(d.drot, last_r)


@settings(max_examples=300, deadline=None)
@given(cycles)
def test_smoother_moves_as_on_numpy(seq) -> None:
    smoother = StepSmoother(CYCLE_S, 0.5, 400.0)
    last_t, last_r = np.zeros(3), np.zeros(3)
    for stood_still, dp, dr in seq:
        if stood_still:
            smoother.robot_stood_still()
            last_t, last_r = np.zeros(3), np.zeros(3)
        out_t, out_r = smoother.step(dp, dr)
        d_t, d_r = np.array(dp) - last_t, np.array(dr) - last_r
        s = min(
            1.0, DV_M / max(np.linalg.norm(d_t), DV_M), DW_RAD / max(np.linalg.norm(d_r), DW_RAD)
        )
        last_t, last_r = last_t + s * d_t, last_r + s * d_r
        assert close(out_t, last_t) and close(out_r, last_r)
        assert smoother.at_rest == (not (any(out_t) or any(out_r)))
        brake = math.ceil(max(np.linalg.norm(last_t) / DV_M, np.linalg.norm(last_r) / DW_RAD))
        assert abs(smoother.brake_cycles() - brake) <= 1  # ceil of nearly equal floats
