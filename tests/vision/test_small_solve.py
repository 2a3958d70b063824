"""solve_small and lstsq_small give what np.linalg.solve and np.linalg.lstsq give, and refuse a
singular matrix the same way."""

import numpy as np
import pytest

from fvs_rsi.vision.small_solve import lstsq_small, solve_small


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


@pytest.mark.parametrize("m", [3, 20, 80, 3000])
def test_lstsq_matches_numpy(m: int) -> None:
    rng = np.random.default_rng(m)
    for _ in range(20):
        a = rng.normal(size=(m, 3)) * rng.uniform(1e-6, 1e3, 3)  # badly scaled columns too
        b = rng.normal(size=m)
        want = np.linalg.lstsq(a, b, rcond=None)[0]
        got = lstsq_small(a, b)
        np.testing.assert_allclose(got, want, rtol=1e-10, atol=1e-14 * abs(want).max())


def test_lstsq_rank_deficient_and_underdetermined_as_numpy() -> None:
    rng = np.random.default_rng(7)
    # Two equal columns: numpy's minimum-norm solution (the cut-off for small singular values).
    a = np.column_stack((np.ones(50), np.ones(50), rng.normal(size=50)))
    b = rng.normal(size=50)
    np.testing.assert_allclose(lstsq_small(a, b), np.linalg.lstsq(a, b, rcond=None)[0], atol=1e-12)
    wide = rng.normal(size=(2, 3))
    np.testing.assert_allclose(
        lstsq_small(wide, np.ones(2)), np.linalg.lstsq(wide, np.ones(2), rcond=None)[0]
    )
