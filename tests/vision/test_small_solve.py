"""solve_small and lstsq_small give what np.linalg.solve and np.linalg.lstsq give, and refuse a
singular matrix the same way; median is np.median to the last bit; planes_through is batched
np.linalg.det and np.linalg.solve on the plane RANSAC's triplets."""

import math

import numpy as np
import pytest

from fvs_rsi.vision.small_solve import lstsq_small, median, planes_through, solve_small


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


def test_median_is_numpys_to_the_last_bit() -> None:
    rng = np.random.default_rng(11)
    for size in [*range(1, 40), 299, 300, 1500]:
        for _ in range(20):
            a = rng.normal(size=size) * 10.0 ** rng.uniform(-6, 6)
            if size > 3:
                a[: size // 3] = a[-1]  # ties
            assert median(a) == float(np.median(a))
    assert math.isnan(median(np.array([])))


def test_planes_through_matches_det_and_solve() -> None:
    rng = np.random.default_rng(12)
    # Triplets of image points (float32 normalised coordinates, as the detector's) whose
    # determinants span the cut-off 1e-6 by decades either side, and w on a noisy plane.
    n = 3000
    first = rng.uniform(-0.9, 0.9, (n, 2))
    spread = 10.0 ** rng.uniform(-4.5, -1.5, (n, 1))
    xy = np.concatenate(
        [first, first + spread * rng.normal(size=(n, 2)), first + spread * rng.normal(size=(n, 2))]
    ).astype(np.float32)
    pts = np.column_stack((xy, np.ones(3 * n, dtype=np.float32))).astype(np.float64)
    wv = 1.6 + 0.3 * pts[:, 0] - 0.2 * pts[:, 1] + rng.normal(size=3 * n) * 1e-3
    tri = np.column_stack((np.arange(n), np.arange(n) + n, np.arange(n) + 2 * n))
    tri[:100, 2] = tri[:100, 0]  # a repeated point
    rng.shuffle(tri)
    a = pts[tri]
    det = np.abs(np.linalg.det(a))
    good = det > 1e-6
    assert np.count_nonzero((det > 1e-7) & ~good) > 100  # near the cut-off on both sides
    assert np.count_nonzero((det < 1e-5) & good) > 100
    assert not np.any(np.abs(det - 1e-6) < 1e-15)  # none within rounding of it
    want = np.linalg.solve(a[good], wv[tri[good]][..., None])[..., 0]
    got = planes_through(pts, wv, tri)
    assert got.shape == want.shape
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9)
    # Each plane passes through its three points.
    resid = np.einsum("kij,kj->ki", a[good], got) - wv[tri[good]]
    assert np.abs(resid).max() < 1e-9
