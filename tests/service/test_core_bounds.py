"""The core's cheap bounds (issue 14) against the exact values they stand in for.

_fit_bound lets _fit skip building R(A, B, C) for the camera's motion, and the braked check
of the POSCORR envelope skips the rotation R(k·A, k·B, k·C); both are sound only if the bound
is never below the exact value (then a bound within the limit proves the exact value is), and
the decisions must be those of the exact computation. _first_scale lets _fit convert a capped
step once instead of twice: its scale must be the one the exact test takes, to rounding.
"""

from __future__ import annotations

import math
import struct

from hypothesis import given, settings
from hypothesis import strategies as st

from fvs_rsi import rot3
from fvs_rsi.config import MountConfig, PoscorrLimits
from fvs_rsi.control.correction import correction_frame
from fvs_rsi.service.core import _FIT, ServiceCore, on_wire_grid
from tests.helpers import paper_settings

angles = st.floats(-180.0, 180.0)
b_angles = st.floats(-90.0, 90.0)
rotations = st.tuples(angles, b_angles, angles).map(lambda abc: rot3.from_abc_deg(*abc))
mounts = st.builds(
    MountConfig,
    x=st.floats(-1.0, 1.0),
    y=st.floats(-1.0, 1.0),
    z=st.floats(-1.0, 1.0),
    a=angles,
    b=b_angles,
    c=angles,
)
frames = st.sampled_from(["base", "tool"])
# Steps from rest to well past v_max·τ / w_max·τ (0.2 mm, 0.04° a cycle by default), and a few
# far larger ones: the bound must hold for any input, not only the servo's.
lengths = st.sampled_from([0.0, 1e-9, 1e-6, 1e-4, 2e-4, 1e-3, 0.1])
turns = st.sampled_from([0.0, 1e-9, 1e-6, 7e-4, 1e-3, 0.5, 3.0])
units = st.tuples(*[st.floats(-1.0, 1.0)] * 3).filter(lambda v: math.hypot(*v) > 1e-3)


def core_with(mount: MountConfig, frame: str) -> ServiceCore:
    s = paper_settings(rsi={"correction_frame": frame})
    return ServiceCore(
        s.model_copy(update={"camera": s.camera.model_copy(update={"mount": mount})})
    )


def scaled(v: tuple[float, float, float], length: float) -> rot3.Vec3:
    n = math.hypot(*v)
    return (v[0] * length / n, v[1] * length / n, v[2] * length / n)


def core_and_step(mount, frame, r_base_tcp, t_dir, t_len, w_dir, w_len):
    """A core at this TCP orientation (its cycle's F and ℓ set) and a camera step."""
    core = core_with(mount, frame)
    core._korr_frame = correction_frame(r_base_tcp, core._r_tcp_cam, core._lever_tcp, frame)
    return core, scaled(t_dir, t_len), scaled(w_dir, w_len)


@given(mounts, frames, rotations, units, lengths, units, turns, st.floats(0.01, 1.0))
@settings(max_examples=400, deadline=None)
def test_the_fit_bound_is_never_below_the_exact_motion(
    mount, frame, r_base_tcp, t_dir, t_len, w_dir, w_len, scale
) -> None:
    core, dp, drot = core_and_step(mount, frame, r_base_tcp, t_dir, t_len, w_dir, w_len)
    values = core._rkorr(dp, drot, scale)
    bound = core._fit_bound(values, math.hypot(*dp) * 1e3 * scale, math.hypot(*drot) * scale)
    exact = core._worst(values)[0]
    assert bound >= exact
    # and it is a useful bound: the slack is rounding-sized, not a factor
    assert bound <= exact * (1.0 + 1e-6) + 2e-5  # 1e-6·(1 + |ℓ|) mm of 0.2 mm


@given(mounts, frames, rotations, units, st.floats(0.0, 2e-4), units, st.floats(0.0, 7e-4))
@settings(max_examples=200, deadline=None)
def test_fit_takes_the_step_the_exact_test_takes(
    mount, frame, r_base_tcp, t_dir, t_len, w_dir, w_len
) -> None:
    # The fitted step, bit for bit, is what the exact test alone gives.
    core, dp, drot = core_and_step(mount, frame, r_base_tcp, t_dir, t_len, w_dir, w_len)
    fitted = core._fit(dp, drot)
    core._fit_bound = lambda *args: math.inf  # type: ignore[method-assign]
    assert core._fit(dp, drot) == fitted


@given(mounts, frames, rotations, units, lengths, units, turns)
@settings(max_examples=600, deadline=None)
def test_the_first_scale_is_the_one_the_exact_test_takes(
    mount, frame, r_base_tcp, t_dir, t_len, w_dir, w_len
) -> None:
    # Skipping the conversion at scale 1 is right only where the exact worst motion of that
    # conversion is over the fit, and the scale is then the exact test's own, to rounding.
    core, dp, drot = core_and_step(mount, frame, r_base_tcp, t_dir, t_len, w_dir, w_len)
    exact = core._worst(core._rkorr(dp, drot, 1.0))[0]
    scale = core._first_scale(dp, drot, math.hypot(*dp) * 1e3, math.hypot(*drot))
    if scale != 1.0:
        assert exact > _FIT
        assert math.isclose(scale, _FIT * 0.999 / exact, rel_tol=1e-10)
    else:  # and it skips wherever the exact worst is clearly over
        assert exact <= _FIT * (1.0 + 1e-8)


@given(mounts, frames, rotations, units, st.floats(1.5e-4, 1e-3), units, st.floats(0.0, 3e-3))
@settings(max_examples=300, deadline=None)
def test_a_capped_step_is_converted_once(
    mount, frame, r_base_tcp, t_dir, t_len, w_dir, w_len
) -> None:
    # At and over v_max·τ (0.2 mm) or w_max·τ (0.04°): one conversion fewer than the exact
    # test's (one where the scale is linear enough, as at the cap), the fitted step within the
    # fit and the two-conversion fit's to rounding (so the same wire values but at a half-way
    # value).
    core, dp, drot = core_and_step(mount, frame, r_base_tcp, t_dir, t_len, w_dir, w_len)
    convert = core._rkorr
    calls = []
    core._rkorr = lambda *args: calls.append(args) or convert(*args)  # type: ignore[method-assign]
    fitted = core._fit(dp, drot)
    assert fitted is not None and core._fitted is not None
    values = core._fitted[2]
    assert core._worst(values)[0] <= _FIT
    once = len(calls)
    calls.clear()
    core._first_scale = lambda *args: 1.0  # type: ignore[method-assign]
    two_step = core._fit(dp, drot)
    assert two_step is not None and core._fitted is not None
    if core._worst(convert(dp, drot, 1.0))[0] > _FIT * (1.0 + 1e-8):
        assert once == len(calls) - 1
        if t_len <= 2e-4 and w_len <= 7e-4:  # at the cap
            assert once == 1
    for a, b in zip(values, core._fitted[2], strict=True):
        assert abs(a - b) <= 1e-12
    for a, b in zip((*fitted[0], *fitted[1]), (*two_step[0], *two_step[1]), strict=True):
        assert abs(a - b) <= 1e-12 * max(t_len, w_len)


korrs = st.tuples(
    *[st.floats(-0.2, 0.2)] * 3, *[st.floats(-0.05, 0.05)] * 3
)  # RKorr within the limits, mm and deg


@given(
    frames,
    st.floats(0.0, 60.0),
    rotations,
    st.tuples(*[st.floats(-0.2, 0.2)] * 3),
    korrs,
    st.floats(0.0, 5e-4),
    st.floats(0.1, 60.0),
)
@settings(max_examples=600, deadline=None)
def test_the_braked_envelope_check_decides_as_the_exact_one(
    frame, acc_angle_deg, axis_rot, acc_p, korr, last_step_m, max_rot_deg
) -> None:
    # The accumulated correction at any angle (near the limit too), a step, and the smoother's
    # last step (how far the ramp still goes): the bounded check says what the exact says.
    s = paper_settings(rsi={"correction_frame": frame})
    limits = PoscorrLimits(max_rot_deg=max_rot_deg)
    core = ServiceCore(s.model_copy(update={"rsi": s.rsi.model_copy(update={"poscorr": limits})}))
    core.smoother.last_dp_m = (last_step_m, 0.0, 0.0)
    axis = rot3.rotate(axis_rot, (1.0, 0.0, 0.0))
    w = math.radians(acc_angle_deg)
    acc_t = (rot3.from_rotvec(axis[0] * w, axis[1] * w, axis[2] * w), acc_p)
    acc_deg = rot3.angle_deg(acc_t[0])
    k = (core.smoother.brake_cycles() + 1) / 2
    braked = core._applied(acc_t, tuple(v * k for v in korr))
    assert core._braked_inside_envelope(acc_t, acc_deg, korr) == core._inside_envelope(braked)
    # The bound itself: the braked rotation turns at most acc_deg + k·(|A| + |B| + |C|).
    assert rot3.angle_deg(braked[0]) <= acc_deg + k * sum(map(abs, korr[3:])) + 1e-9


def test_the_bound_holds_on_a_long_mirror() -> None:
    # The mirror is a product of many float rotations; its rounding stays far below the 1e-4°
    # the braked check leaves: 20,000 increments at the rotation limit, each check exact.
    core = ServiceCore(paper_settings())
    acc = core._acc
    korr = (0.0, 0.0, 0.0, 0.03, -0.02, 0.01)
    for n in range(20_000):
        acc = core._applied(acc, korr)
        if n % 1000 == 0:
            bound = rot3.angle_deg(acc[0]) + 3 * sum(map(abs, korr[3:]))
            assert rot3.angle_deg(core._applied(acc, tuple(3 * v for v in korr))[0]) <= bound
    r = acc[0]
    gram = rot3.mul(rot3.transpose(r), r)
    assert max(abs(g - i) for g, i in zip(gram, rot3.IDENTITY, strict=True)) < 1e-10


@given(frames, st.lists(korrs, min_size=1, max_size=40), st.integers(1, 400))
@settings(max_examples=150, deadline=None)
def test_the_turn_bound_is_never_below_the_mirrors_angle(frame, steps, cycles) -> None:
    # The mirror turned by RKorrs that go on and come back (the steps repeat, some reversed):
    # the bound the envelope checks take must never be below the exact angle, and never far
    # above it (it is taken fresh once it may have drifted 0.01°).
    core = ServiceCore(paper_settings(rsi={"correction_frame": frame}))
    for n in range(cycles):
        korr = steps[n % len(steps)]
        if n // len(steps) % 2:
            korr = tuple(-v for v in korr)
        core._korr_deg = rot3.angle_deg(core._increment_rot(korr))  # as the last check gives it
        acc_t = core._applied(core._acc, korr)
        bound, drift = core._turn_bound(acc_t)
        exact = rot3.angle_deg(acc_t[0])
        assert exact <= bound <= exact + 0.02 + 1e-6
        core._acc_before, core._acc = core._acc, acc_t
        core._acc_turn = (acc_t, bound, drift)
    # A mirror set from elsewhere (a discounted answer): its angle is not assumed.
    core._acc = core._acc_before
    korr = steps[0]
    core._korr_deg = rot3.angle_deg(core._increment_rot(korr))
    acc_t = core._applied(core._acc, korr)
    assert core._turn_bound(acc_t) == (rot3.angle_deg(acc_t[0]), 0.0)


def test_the_check_and_the_mirror_share_one_rotation() -> None:
    # R(A, B, C) of the RKorr the last check passed is built once and applied by the mirror:
    # it must be the rotation of that very RKorr, and a new tuple gets its own.
    core = ServiceCore(paper_settings())
    korr = (0.1, -0.05, 0.02, 0.03, -0.01, 0.02)
    core._camera_motion(korr)
    assert core._increment_rot(korr) == rot3.from_abc_deg(*korr[3:])
    other = (0.1, -0.05, 0.02, 0.0, 0.0, 0.01)
    assert core._increment_rot(other) == rot3.from_abc_deg(*other[3:])
    assert core._increment_rot(korr) == rot3.from_abc_deg(*korr[3:])


def same_float(a: float, b: float) -> bool:
    return struct.pack("<d", a) == struct.pack("<d", b) or (math.isnan(a) and math.isnan(b))


ties = st.integers(-(10**9), 10**9).flatmap(
    lambda k: st.sampled_from([-2, -1, 0, 1, 2]).map(lambda step: _step_from((k + 0.5) / 1e4, step))
)


def _step_from(v: float, ulps: int) -> float:
    for _ in range(abs(ulps)):
        v = math.nextafter(v, math.inf if ulps > 0 else -math.inf)
    return v


wire_values = (
    st.floats(allow_nan=True, allow_infinity=True)
    | st.floats(-1.0, 1.0)
    | st.floats(-1e-4, 1e-4)
    | st.floats(-1e4, 1e4)
    | ties
    | st.sampled_from([0.0, -0.0, 5e-5, -5e-5, 1.5e-4, -2.5e-4, 999.99995, 1e3, -1e3])
)


@given(st.tuples(*[wire_values] * 6))
@settings(max_examples=3000, deadline=None)
def test_the_wire_grid_is_round_to_the_bit(values: tuple[float, ...]) -> None:
    # What is checked is what is sent: the grid must be round(v, 4) exactly, zero signs and
    # half-way cases included (a different float would be a different byte on the wire).
    got = on_wire_grid(values)
    assert all(same_float(g, round(v, 4)) for g, v in zip(got, values, strict=True))
