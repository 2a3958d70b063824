"""Small dense linear algebra for the detector's fits without numpy's per-call overhead (pure).

np.linalg.solve and np.linalg.lstsq spend several to tens of microseconds per call on argument
checks, error-state handling and (lstsq) a workspace query around one LAPACK routine; the
detector calls them tens of times per candidate on systems of 2-4 unknowns. These call the same
LAPACK routines directly (scipy's: gesv, LU with partial pivoting; gelsd, SVD least squares with
numpy's default cut-off for small singular values and the optimal workspace, which numpy queries
too) and keep numpy's contract: a singular matrix raises numpy.linalg.LinAlgError.
"""

from __future__ import annotations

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
