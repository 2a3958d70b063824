"""Small dense linear algebra for the detector's fits without numpy's per-call overhead (pure).

np.linalg.solve and np.linalg.lstsq spend several to tens of microseconds per call on argument
checks, error-state handling and (lstsq) a workspace query around one LAPACK routine; the
detector calls them tens of times per candidate on systems of 2-4 unknowns. These call the same
LAPACK routines directly (scipy's: gesv, LU with partial pivoting; gelsd, SVD least squares with
numpy's default cut-off for small singular values and the optimal workspace, which numpy queries
too) and keep numpy's contract: a singular matrix raises numpy.linalg.LinAlgError.

``planes_through`` solves the plane RANSAC's 3x3 systems by Cramer's rule on 1-D columns (a
batched np.linalg.det and np.linalg.solve cost about three times as much on 96 of them);
``median`` is np.median of a 1-D array by one partition (np.median's own wrapping costs four
times the partition on the few hundred residuals the plane's noise scale is measured on).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from scipy.linalg import lapack

_EPS = float(np.finfo(np.float64).eps)


def solve_small(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with a @ x = b for a square float64 ``a`` and a vector ``b``."""
    _, _, x, info = lapack.dgesv(a, b)
    if info > 0:
        raise np.linalg.LinAlgError("Singular matrix")
    if info < 0:
        raise ValueError(f"gesv: argument {-info} is invalid")
    return x


def lstsq_small(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """np.linalg.lstsq(a, b, rcond=None)[0] for a float64 ``a`` (m x n) and a vector ``b``."""
    m, n = a.shape
    if m < n:
        return np.linalg.lstsq(a, b, rcond=None)[0]
    work, iwork = _gelsd_workspace(m, n)
    x, _, _, info = lapack.dgelsd(a, b, work, iwork, _EPS * max(m, n))
    if info > 0:
        raise np.linalg.LinAlgError("SVD did not converge in Linear Least Squares")
    if info < 0:
        raise ValueError(f"gelsd: argument {-info} is invalid")
    return x[:n]


@lru_cache(maxsize=512)
def _gelsd_workspace(m: int, n: int) -> tuple[int, int]:
    work, iwork, info = lapack.dgelsd_lwork(m, n, 1, -1.0)
    if info != 0:
        raise ValueError(f"gelsd workspace query failed ({info})")
    return int(work), int(iwork)


def median(a: np.ndarray) -> float:
    """np.median of a 1-D float array with no NaN: the middle element of a partition, or the
    mean (a + b) / 2 of the middle two, as np.median takes them; NaN for an empty array."""
    n = a.size
    if n == 0:
        return math.nan
    m = n // 2
    if n % 2:
        return float(np.partition(a, m)[m])
    part = np.partition(a, (m - 1, m))
    return float((part[m - 1] + part[m]) / 2.0)


def planes_through(pts: np.ndarray, wv: np.ndarray, tri: np.ndarray) -> np.ndarray:
    """The planes w = a·xn + b·yn + c (rows (a, b, c)) through the triplets of points ``tri``
    (k, 3 indices into the rows (xn, yn, 1) of ``pts`` and into ``wv``), leaving out those whose
    3x3 system has |det| <= 1e-6 (near-collinear points): what np.linalg.det and
    np.linalg.solve give, by Cramer's rule in the differences to the first point. It rounds
    differently from their LU in the last bits only; the plane RANSAC's hypotheses only choose,
    by their inlier counts, which points its least-squares refit takes."""
    x, y = pts[:, 0], pts[:, 1]
    i0, i1, i2 = tri[:, 0], tri[:, 1], tri[:, 2]
    x0, y0, w0 = x[i0], y[i0], wv[i0]
    dx1, dy1, dw1 = x[i1] - x0, y[i1] - y0, wv[i1] - w0
    dx2, dy2, dw2 = x[i2] - x0, y[i2] - y0, wv[i2] - w0
    det = dx1 * dy2 - dx2 * dy1
    good = np.abs(det) > 1e-6
    a = np.divide(dw1 * dy2 - dw2 * dy1, det, out=np.zeros_like(det), where=good)
    b = np.divide(dx1 * dw2 - dx2 * dw1, det, out=np.zeros_like(det), where=good)
    return np.column_stack((a, b, w0 - a * x0 - b * y0)).compress(good, axis=0)
