"""Inverse depth w = 1/z (1/m) of a depth image block, 0 where there is no usable depth (pure).

The detector works in inverse depth (vision/detector.py: the stereo noise is constant in it).
A Z16 frame has only 65,536 possible values, so for unsigned 16- and 8-bit frames w comes from a
table built once per (units, range): one gather per pixel instead of a conversion, two compares
and a division, with exactly the same float32 results (the table holds what the direct
computation gives for each value).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np


def inverse_depth(raw: np.ndarray, units_m: float, min_m: float, max_m: float) -> np.ndarray:
    """float32 1/z for ``raw`` (integers in ``units_m``, or floats in metres: NaN and ±inf
    are no depth), 0 outside [min_m, max_m]."""
    if raw.dtype in (np.uint16, np.uint8):
        return np.take(_table(float(units_m), float(min_m), float(max_m)), raw)
    if np.issubdtype(raw.dtype, np.integer):
        z = raw.astype(np.float32) * np.float32(units_m)
    else:
        z = np.nan_to_num(raw.astype(np.float32), nan=0.0, posinf=0.0, neginf=0.0)
    return _reciprocal_in_range(z, min_m, max_m)


def _reciprocal_in_range(z: np.ndarray, min_m: float, max_m: float) -> np.ndarray:
    ok = (z >= min_m) & (z <= max_m)
    w = np.zeros_like(z)
    np.divide(np.float32(1.0), z, out=w, where=ok)
    return w


@lru_cache(maxsize=8)
def _table(units_m: float, min_m: float, max_m: float) -> np.ndarray:
    z = np.arange(65536, dtype=np.uint16).astype(np.float32) * np.float32(units_m)
    table = _reciprocal_in_range(z, min_m, max_m)
    table.flags.writeable = False  # shared by every call: never handed out to be written
    return table
