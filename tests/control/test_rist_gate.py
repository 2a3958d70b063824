import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from fvs_rsi import rot3
from fvs_rsi.control.rist_gate import RistGate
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
