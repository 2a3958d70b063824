import itertools
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from fvs_rsi.control.supervisor import State, Supervisor

CYCLE_S = 0.004
DECEL = 0.5  # m/s²
ALPHA_DECEL = 400.0  # deg/s²
DV_M = DECEL * CYCLE_S**2
DW_RAD = math.radians(ALPHA_DECEL) * CYCLE_S**2
FULL = np.array([0.0002, 0.0, 0.0])  # v_max·τ at 50 mm/s
ROT = np.array([0.0, math.radians(0.16), 0.0])


def make() -> Supervisor:
    return Supervisor(CYCLE_S, DECEL, ALPHA_DECEL, stop_cycles=5)


def norm(v: np.ndarray) -> float:
    return float(np.linalg.norm(v))


def test_waits_with_zero_until_a_pose_arrives() -> None:
    sup = make()
    d = sup.decide(None, None, "no hole pose yet")
    assert sup.state is State.WAITING
    assert not d.dp_m.any() and not d.drot_rad.any() and not d.stop


def test_start_ramps_up_instead_of_jumping_to_full_speed() -> None:
    sup = make()
    sizes = [norm(sup.decide(FULL, ROT, None).dp_m) for _ in range(40)]
    assert sizes[0] == DV_M  # not 0.2 mm in the first cycle
    assert all(b - a <= DV_M + 1e-15 for a, b in itertools.pairwise(sizes))
    assert sizes[-1] == norm(FULL)
    assert sup.state is State.TRACKING


def test_loss_of_trust_ramps_down_at_decel_then_holds_and_resumes() -> None:
    sup = make()
    for _ in range(60):
        sup.decide(FULL, ROT, None)
    sizes = []
    states = []
    for _ in range(40):
        d = sup.decide(FULL, ROT, "hole pose is 0.3 s old")
        sizes.append(norm(d.dp_m))
        states.append(sup.state)
        assert not d.stop
    # Never a jump: each cycle loses at most decel·τ² of step, and the direction is kept.
    prev = norm(FULL)
    for s in sizes:
        assert prev - s <= DV_M + 1e-15
        assert s <= prev
        prev = s
    assert sizes[-1] == 0.0
    assert states[0] is State.RAMPING and states[-1] is State.HOLDING
    assert sup.reason == "hole pose is 0.3 s old"
    d = sup.decide(FULL, ROT, None)
    assert sup.state is State.TRACKING and norm(d.dp_m) == DV_M


def test_stop_sends_stop_for_the_configured_cycles() -> None:
    sup = make()
    sup.decide(FULL, ROT, None)  # a step of decel·τ²: one braking cycle
    sup.request_stop("envelope")
    braking = sup.decide(FULL, ROT, None)
    assert not braking.stop and not braking.dp_m.any() and braking.message == "envelope"
    flags = [sup.decide(FULL, ROT, None) for _ in range(7)]
    assert all(d.stop and not d.dp_m.any() and d.message == "envelope" for d in flags)
    assert sup.state is State.STOPPED
    sup.reset()
    assert sup.state is State.WAITING


def test_a_stop_at_speed_brakes_at_decel_before_stop_is_sent() -> None:
    sup = make()
    for _ in range(60):
        sup.decide(FULL, ROT, None)
    sup.request_stop("fvs-rsi shutting down")
    sizes, stops = [norm(FULL)], []
    while len(stops) < 5:
        d = sup.decide(FULL, ROT, None)
        if d.stop:
            stops.append(d)
            continue
        sizes.append(norm(d.dp_m))
    falls = [a - b for a, b in itertools.pairwise(sizes)]
    assert sizes[-1] == 0.0 and len(sizes) == 26  # 0.2 mm in 8 µm decrements: 25 cycles
    assert all(0.0 <= f <= DV_M + 1e-15 for f in falls)
    assert all(not d.dp_m.any() for d in stops) and sup.state is State.STOPPED


def test_a_hard_stop_skips_the_ramp() -> None:
    sup = make()
    for _ in range(60):
        sup.decide(FULL, ROT, None)
    sup.request_stop("internal fault", hard=True)
    d = sup.decide(FULL, ROT, None)
    assert d.stop and not d.dp_m.any() and sup.sending_stop


def test_ramps_continue_from_what_was_sent() -> None:
    sup = make()
    for _ in range(60):
        sup.decide(FULL, ROT, None)
    sup.sent(FULL / 2, ROT / 2)
    d = sup.decide(FULL, ROT, "doubt")
    assert math.isclose(norm(d.dp_m), norm(FULL) / 2 - DV_M)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.booleans(),
            st.lists(st.floats(-3e-4, 3e-4), min_size=3, max_size=3),
            st.lists(st.floats(-0.003, 0.003), min_size=3, max_size=3),
        ),
        min_size=1,
        max_size=80,
    )
)
def test_step_magnitude_never_grows_faster_than_the_ramp(cycles) -> None:
    sup = make()
    prev_t, prev_r = 0.0, 0.0
    for trusted, dp, dr in cycles:
        d = sup.decide(np.array(dp), np.array(dr), None if trusted else "doubt")
        t, r = norm(d.dp_m), norm(d.drot_rad)
        assert np.isfinite(d.dp_m).all() and np.isfinite(d.drot_rad).all()
        assert t <= prev_t + DV_M + 1e-15
        assert r <= prev_r + DW_RAD + 1e-15
        if not trusted:
            assert prev_t - t <= DV_M + 1e-15 and prev_r - r <= DW_RAD + 1e-15
        prev_t, prev_r = t, r
