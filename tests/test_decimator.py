import numpy as np
import pytest

from fvs_rsi.decimator import Decimator


def kept(rate_hz: float, times_s: np.ndarray) -> np.ndarray:
    d = Decimator(rate_hz)
    return np.array([t for t in times_s if d.due(float(t))])


def test_250_hz_cycles_thinned_to_50_hz_keep_every_fifth_despite_jitter() -> None:
    rng = np.random.default_rng(1)
    times = np.arange(2500) * 0.004 + rng.uniform(-0.0008, 0.0008, 2500)
    out = kept(50.0, times)
    assert len(out) == 500
    np.testing.assert_allclose(np.diff(out), 0.02, atol=0.002)


def test_a_30_fps_camera_thinned_to_10_hz_keeps_every_third_frame() -> None:
    rng = np.random.default_rng(2)
    times = np.arange(300) / 30.0 + rng.uniform(-0.003, 0.003, 300)
    assert len(kept(10.0, times)) == 100


def test_after_a_gap_the_grid_restarts_instead_of_bursting() -> None:
    times = np.concatenate((np.arange(50) * 0.004, 5.0 + np.arange(50) * 0.004))
    out = kept(50.0, times)
    assert np.all(np.diff(out) >= 0.02 - 1e-9)
    assert len(out) == 20


def test_a_rate_must_be_positive() -> None:
    with pytest.raises(ValueError):
        Decimator(0.0)
