"""The β limiter: the paper's formulas, the coupled mode, the acceleration limit (hypothesis)."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from fvs_rsi.config import ControlConfig
from fvs_rsi.control.limiter import StepLimiter

TOL = 1e-12
# Subnormals carry too few digits for a relative 1e-12 check; no real step is one.
component = st.floats(-1e4, 1e4, allow_nan=False, allow_infinity=False, allow_subnormal=False)
vec3 = st.tuples(component, component, component)
maybe_zero_vec3 = st.one_of(st.just((0.0, 0.0, 0.0)), vec3)
controls = st.builds(
    ControlConfig,
    cycle_s=st.floats(1e-4, 0.1),
    v_max=st.floats(1e-3, 2.0),
    w_max=st.floats(1e-2, 360.0),
    beta_p=st.floats(1e-6, 1.0),
    beta_r=st.floats(1e-6, 1.0),
    limiter=st.sampled_from(["paper", "coupled"]),
    a_max=st.one_of(st.none(), st.floats(1e-3, 50.0)),
    alpha_max=st.one_of(st.none(), st.floats(1e-2, 5000.0)),
)


def norm(v: tuple[float, float, float]) -> float:
    return math.hypot(*v)


def within(value: float, bound: float) -> bool:
    return value <= bound * (1.0 + TOL)


@given(controls, st.lists(st.tuples(maybe_zero_vec3, maybe_zero_vec3), min_size=1, max_size=30))
@settings(max_examples=300, deadline=None)
def test_steps_respect_velocity_and_acceleration_limits(control, newton_steps) -> None:
    limiter = StepLimiter(control)
    tau = control.cycle_s
    max_t, max_r = control.v_max * tau, math.radians(control.w_max * tau)
    prev_t = prev_r = (0.0, 0.0, 0.0)
    for newton_t, newton_r in newton_steps:
        dt, dr = limiter.limit(newton_t, newton_r)
        assert all(math.isfinite(v) for v in (*dt, *dr))
        assert within(norm(dt), max_t)
        assert within(norm(dr), max_r)
        if control.a_max is not None:
            change = norm(tuple(a - b for a, b in zip(dt, prev_t, strict=True)))
            assert within(change, control.a_max * tau * tau)
        if control.alpha_max is not None:
            change = norm(tuple(a - b for a, b in zip(dr, prev_r, strict=True)))
            assert within(change, math.radians(control.alpha_max) * tau * tau)
        prev_t, prev_r = dt, dr


@given(controls, vec3)
@settings(max_examples=200, deadline=None)
def test_zero_stays_zero(control, other) -> None:
    limiter = StepLimiter(control)
    assert limiter.limit((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)) == ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    # A zero part stays zero while the other one moves (paper mode limits them separately).
    if control.limiter == "paper":
        limiter.reset()
        assert limiter.limit(other, (0.0, 0.0, 0.0))[1] == (0.0, 0.0, 0.0)
        limiter.reset()
        assert limiter.limit((0.0, 0.0, 0.0), other)[0] == (0.0, 0.0, 0.0)


@given(vec3, vec3)
@settings(max_examples=200, deadline=None)
def test_paper_mode_is_the_papers_beta(newton_t, newton_r) -> None:
    control = ControlConfig(beta_p=0.001, beta_r=0.002)
    dt, dr = StepLimiter(control).limit(newton_t, newton_r)
    for newton, out, gain, cap in (
        (newton_t, dt, 0.001, 0.05 * 0.004),
        (newton_r, dr, 0.002, math.radians(40.0 * 0.004)),
    ):
        n = norm(newton)
        if n == 0.0:
            continue
        beta = min(gain * n, cap)  # β = min(β'·|Δ|, max·τ); Δ_robot = β·Δ/|Δ|
        assert out == pytest.approx(tuple(beta / n * v for v in newton), rel=1e-12, abs=1e-300)


def test_paper_mode_caps_each_part_alone() -> None:
    limiter = StepLimiter(ControlConfig())
    dt, dr = limiter.limit((0.0, 0.3, 0.4), (0.01, 0.0, 0.0))
    assert dt == pytest.approx((0.0, 0.00012, 0.00016))  # capped at 0.2 mm, direction kept
    assert dr == pytest.approx((1e-5, 0.0, 0.0))  # β'·Δr, far below the 0.16° cap


@given(
    vec3,
    vec3,
    st.floats(1e-4, 1.0),
    st.one_of(st.none(), st.floats(1e-3, 50.0)),
    st.one_of(st.none(), st.floats(1e-2, 5000.0)),
)
@settings(max_examples=300, deadline=None)
def test_coupled_mode_keeps_the_newton_direction(
    newton_t, newton_r, gain, a_max, alpha_max
) -> None:
    control = ControlConfig(
        limiter="coupled", beta_p=gain, beta_r=gain, a_max=a_max, alpha_max=alpha_max
    )
    # From rest, so the acceleration limit (one common factor too) must keep the direction.
    dt, dr = StepLimiter(control).limit(newton_t, newton_r)
    newton = (*newton_t, *newton_r)
    out = (*dt, *dr)
    n = math.hypot(*newton)
    if n == 0.0:
        assert out == (0.0,) * 6
        return
    # One factor for all five (six) components: out = s·newton with 0 < s <= β'.
    s = math.hypot(*out) / n
    assert 0.0 < s <= gain * (1 + TOL)
    assert out == pytest.approx(tuple(s * v for v in newton), rel=1e-9, abs=1e-15 * n)


def test_acceleration_limit_ramps_up_from_rest_and_down_to_rest() -> None:
    control = ControlConfig(a_max=0.5, alpha_max=100.0)
    limiter = StepLimiter(control)
    dv = 0.5 * 0.004**2  # m per cycle per cycle
    sizes = [norm(limiter.limit((1.0, 0.0, 0.0), (0.0, 0.0, 0.0))[0]) for _ in range(30)]
    assert sizes[:5] == pytest.approx([dv * (k + 1) for k in range(5)])
    assert sizes[-1] == pytest.approx(0.05 * 0.004)  # reached the v_max cap after 25 cycles
    down = [norm(limiter.limit((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))[0]) for _ in range(30)]
    assert down[0] == pytest.approx(0.05 * 0.004 - dv)
    assert down[-1] == 0.0
    limiter.limit((1.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    limiter.reset()
    assert norm(limiter.limit((1.0, 0.0, 0.0), (0.0, 0.0, 0.0))[0]) == pytest.approx(dv)
