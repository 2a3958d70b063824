import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from fvs_rsi import rot3
from fvs_rsi.control.rist_gate import RistGate, turn_bound_sq
from fvs_rsi.pose import pose_to_matrix

steps = st.lists(
    st.tuples(
        st.floats(-0.01, 0.01), st.floats(-0.01, 0.01), st.floats(-0.01, 0.01),
        st.floats(-2.0, 2.0), st.floats(-2.0, 2.0), st.floats(-2.0, 2.0),
        st.sampled_from([0.0, 0.0, 0.0, 1.0, 1e6]),  # now and then a jump far out of reach
    ),
    max_size=60,
)  # fmt: skip


@given(steps)
@settings(max_examples=200, deadline=None)
def test_the_pose_as_floats_is_judged_as_the_4x4(moves: list[tuple[float, ...]]) -> None:
    # The service passes floats only (no 4x4 per packet): the same verdicts, the same anchor.
    on_floats, on_matrix = (RistGate(4.0, 0.25, 45.0, 0.004, confirm_cycles=5) for _ in "ab")
    x, y, z, a, b, c = 1.2, 0.1, 0.9, 10.0, 20.0, 30.0
    for k, (dx, dy, dz, da, db, dc, jump) in enumerate(moves):
        x, y, z, a, b, c = x + dx + jump, y + dy, z + dz, a + da, b + db, c + dc
        t = pose_to_matrix(x, y, z, a, b, c)
        pose = rot3.of_rows(t.tolist())
        assert on_floats.check(k * 0.004, None, pose) == on_matrix.check(k * 0.004, t)
        assert on_floats.last_pose == on_matrix.last_pose
        assert on_floats.reanchored == on_matrix.reanchored
        assert on_floats.refused == on_matrix.refused
        last = on_floats.last_t
        assert (last is None) == (on_floats.last_pose is None)
        if last is not None:
            assert np.array_equal(last, np.array(rot3.transform_rows(*on_floats.last_pose)))


rotations = st.tuples(st.floats(-180, 180), st.floats(-90, 90), st.floats(-180, 180)).map(
    lambda abc: rot3.from_abc_deg(*abc)
)
turns = st.tuples(*[st.floats(-1.0, 1.0)] * 3, st.sampled_from([0.0, 1e-9, 1e-4, 0.01, 0.5, 3.1]))


@given(rotations, turns, st.floats(1e-6, 200.0))
@settings(max_examples=1000, deadline=None)
def test_the_turn_bound_is_never_below_the_angle_and_decides_as_it(
    a: rot3.Rot, turn: tuple[float, ...], max_deg: float
) -> None:
    # The gate skips the exact angle where the bound is 0.1 % inside its limit: the bound must
    # never be below the angle the exact test computes, and then the verdict is the same.
    wx, wy, wz, size = turn
    n = math.hypot(wx, wy, wz) or 1.0
    b = rot3.mul(rot3.from_rotvec(wx * size / n, wy * size / n, wz * size / n), a)
    exact = rot3.relative_angle_deg(a, b)
    bound_sq = turn_bound_sq(a, b)
    assert math.sqrt(bound_sq) >= exact
    # and a useful one: at most π/2 times the angle (near 0), or the rounding (1e-16 a term)
    assert math.sqrt(bound_sq) <= exact * (math.pi / 2 + 1e-9) + 1e-6
    if bound_sq <= (0.999 * max_deg) ** 2:
        assert not exact > max_deg
    gate = RistGate(4.0, 1e3, max_deg / 0.004, 0.004)
    limit_deg = gate._max_deg_s * (max(0.0, 0.0) + gate._cycle_s)  # as the gate forms it
    p = (1.0, 0.0, 1.0)
    assert gate._moved_too_far((a, p), 0.0, (b, p), 0.0) == (exact > limit_deg)
