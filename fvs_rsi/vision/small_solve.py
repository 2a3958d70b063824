"""Solve one small dense linear system (2x2 to 4x4: the detector's Gauss-Newton steps) (pure).

np.linalg.solve spends several microseconds per call on argument checks and error-state
handling around LAPACK's gesv; the detector solves tens of such systems per candidate. This
calls gesv directly (scipy's LAPACK: LU with partial pivoting, as numpy's) and keeps numpy's
contract: a singular matrix raises numpy.linalg.LinAlgError.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack


def solve_small(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with a @ x = b for a square float64 ``a`` and a vector ``b``."""
    _, _, x, info = lapack.dgesv(a, b)
    if info > 0:
        raise np.linalg.LinAlgError("Singular matrix")
    if info < 0:
        raise ValueError(f"gesv: argument {-info} is invalid")
    return x
