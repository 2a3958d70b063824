import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from fvs_rsi.pose import abc_to_matrix
from fvs_rsi.quaternion import matrix_to_quaternion, quaternion_to_matrix

angle = st.floats(-180.0, 180.0)


@given(angle, angle, angle)
def test_a_rotation_survives_the_round_trip(a: float, b: float, c: float) -> None:
    rot = abc_to_matrix(a, b, c)
    q = matrix_to_quaternion(rot)
    assert q[3] >= 0.0 and abs(np.linalg.norm(q) - 1.0) < 1e-12
    np.testing.assert_allclose(quaternion_to_matrix(*q), rot, atol=1e-12)


@pytest.mark.parametrize("diag", [(1, -1, -1), (-1, 1, -1), (-1, -1, 1), (1, 1, 1)])
def test_half_turns_and_identity(diag: tuple[int, int, int]) -> None:
    rot = np.diag(np.array(diag, dtype=float))
    np.testing.assert_allclose(quaternion_to_matrix(*matrix_to_quaternion(rot)), rot, atol=1e-15)


def test_a_zero_quaternion_is_refused() -> None:
    with pytest.raises(ValueError):
        quaternion_to_matrix(0.0, 0.0, 0.0, 0.0)
