"""Inverse depth from the table equals the direct float32 computation, for every Z16 value."""

import numpy as np
import pytest

from fvs_rsi.vision.inverse_depth import inverse_depth


def direct(raw: np.ndarray, units_m: float, lo: float, hi: float) -> np.ndarray:
    z = raw.astype(np.float32) * np.float32(units_m)
    w = np.zeros_like(z)
    np.divide(np.float32(1.0), z, out=w, where=(z >= lo) & (z <= hi))
    return w


@pytest.mark.parametrize("units_m", [0.001, 0.0001, 0.00025])
def test_every_z16_value_matches_the_direct_computation(units_m: float) -> None:
    raw = np.arange(65536, dtype=np.uint16).reshape(256, 256)
    got = inverse_depth(raw, units_m, 0.15, 4.0)
    assert got.dtype == np.float32
    np.testing.assert_array_equal(got, direct(raw, units_m, 0.15, 4.0))
    assert got[0, 0] == 0.0  # no depth
    # A strided view (the detector's half-resolution image) and 8-bit frames too.
    np.testing.assert_array_equal(inverse_depth(raw[::2, ::3], units_m, 0.15, 4.0), got[::2, ::3])
    small = (np.arange(256, dtype=np.uint8)).reshape(16, 16)
    np.testing.assert_array_equal(
        inverse_depth(small, 0.02, 0.15, 4.0), direct(small, 0.02, 0.15, 4.0)
    )


def test_result_is_writable_and_the_range_is_honoured() -> None:
    raw = np.array([[149, 150, 4000, 4001]], dtype=np.uint16)
    w = inverse_depth(raw, 0.001, 0.15, 4.0)
    assert w[0, 0] == 0.0 and w[0, 3] == 0.0 and w[0, 1] == np.float32(1.0) / np.float32(0.15)
    w[0, 0] = 1.0  # a fresh array, not the shared table


def test_other_integers_and_floats() -> None:
    signed = np.array([[-5, 0, 600, 5000]], dtype=np.int32)
    np.testing.assert_array_equal(
        inverse_depth(signed, 0.001, 0.15, 4.0), direct(signed, 0.001, 0.15, 4.0)
    )
    metres = np.array([[np.nan, np.inf, -np.inf, 0.0, 0.5, 9.0]])
    w = inverse_depth(metres, 0.001, 0.15, 4.0)
    np.testing.assert_array_equal(w, np.array([[0, 0, 0, 0, 2.0, 0]], dtype=np.float32))
