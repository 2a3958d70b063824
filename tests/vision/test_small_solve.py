"""solve_small solves like np.linalg.solve and refuses a singular matrix the same way."""

import numpy as np
import pytest

from fvs_rsi.vision.small_solve import solve_small


@pytest.mark.parametrize("k", [2, 3, 4, 5])
def test_matches_numpy_on_normal_equations(k: int) -> None:
    rng = np.random.default_rng(k)
    for _ in range(50):
        jac = rng.normal(size=(120, k))
        a = jac.T @ jac + 1e-12 * np.eye(k)
        b = jac.T @ rng.normal(size=120)
        x = solve_small(a, b)
        np.testing.assert_allclose(x, np.linalg.solve(a, b), rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(a @ x, b, rtol=1e-9, atol=1e-12)


def test_singular_raises_linalg_error() -> None:
    with pytest.raises(np.linalg.LinAlgError):
        solve_small(np.array([[1.0, 2.0], [2.0, 4.0]]), np.ones(2))
    with pytest.raises(np.linalg.LinAlgError):
        solve_small(np.zeros((3, 3)), np.ones(3))
