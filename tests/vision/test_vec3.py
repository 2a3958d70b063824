"""cross3 and norm3 give np.cross and np.linalg.norm to the last bit."""

import numpy as np
import pytest

from fvs_rsi.vision.vec3 import cross3, norm3


@pytest.mark.parametrize("seed", range(5))
def test_cross3_and_norm3_are_numpys_bit_for_bit(seed):
    rng = np.random.default_rng(seed)
    for _ in range(2000):
        # Magnitudes from 1e-6 to 1e6, so the products round differently in every term.
        a = rng.normal(size=3) * 10.0 ** rng.uniform(-6, 6)
        b = rng.normal(size=3) * 10.0 ** rng.uniform(-6, 6)
        assert np.array_equal(cross3(a, b), np.cross(a, b))
        assert norm3(a) == float(np.linalg.norm(a))
    # A view with a stride (a column of a matrix), and a tuple as the second factor.
    m = rng.normal(size=(3, 3))
    assert norm3(m[:, 1]) == float(np.linalg.norm(m[:, 1]))
    assert np.array_equal(cross3(m[:, 0], (0.0, 1.0, 0.0)), np.cross(m[:, 0], (0.0, 1.0, 0.0)))


def test_norm3_of_non_finite_is_non_finite():
    assert np.isnan(norm3(np.array([np.nan, 0.0, 1.0])))
    assert norm3(np.array([np.inf, 0.0, 1.0])) == np.inf
