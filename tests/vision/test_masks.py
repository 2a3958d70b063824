"""The fast mask primitives give exactly what their plain formulations give (random masks,
shapes down to one pixel, a disc with islands and a hole touching the border)."""

import numpy as np
import pytest
from scipy import ndimage

from fvs_rsi.vision.masks import box3_sum, dilate_square, fill_holes, label4

SHAPES = ((1, 1), (1, 7), (6, 1), (2, 2), (37, 53), (120, 212))


@pytest.mark.parametrize("shape", SHAPES)
def test_box3_sum_is_the_edge_padded_3x3_sum(shape: tuple[int, int]) -> None:
    rng = np.random.default_rng(1)
    a = rng.integers(-2, 5, shape).astype(np.int8)
    p = np.pad(a, 1, mode="edge").astype(np.int64)
    want = sum(p[i : i + shape[0], j : j + shape[1]] for i in range(3) for j in range(3))
    got = box3_sum(a)
    assert got.dtype == np.int8 and got.shape == a.shape
    np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("share", [0.2, 0.6, 0.95])
def test_fill_holes_is_scipys(shape: tuple[int, int], share: float) -> None:
    rng = np.random.default_rng(2)
    mask = rng.random(shape) < share
    np.testing.assert_array_equal(fill_holes(mask), ndimage.binary_fill_holes(mask))


def test_fill_holes_fills_islands_not_what_reaches_the_border() -> None:
    v, u = np.mgrid[:60, :80]
    disc = (v - 30) ** 2 + (u - 40) ** 2 < 20**2
    ring = disc & ~((v - 30) ** 2 + (u - 40) ** 2 < 8**2)  # a hole inside: filled
    notch = ring & ~((u > 35) & (u < 38) & (v < 30))  # cut open to the border: stays open
    assert fill_holes(ring)[30, 40] and fill_holes(ring).sum() == disc.sum()
    assert not fill_holes(notch)[30, 40]
    np.testing.assert_array_equal(fill_holes(notch), ndimage.binary_fill_holes(notch))
    assert not fill_holes(np.zeros((4, 4), bool)).any() and fill_holes(np.ones((4, 4), bool)).all()


@pytest.mark.parametrize("shape", SHAPES)
def test_label4_is_ndimage_label(shape: tuple[int, int]) -> None:
    mask = np.random.default_rng(3).random(shape) < 0.55
    labels, count = label4(mask)
    want, want_count = ndimage.label(mask)
    assert count == want_count and isinstance(count, int)
    np.testing.assert_array_equal(labels, want)


@pytest.mark.parametrize("shape", SHAPES)
@pytest.mark.parametrize("reach", [1, 3])
def test_dilate_square_is_the_maximum_filter(shape: tuple[int, int], reach: int) -> None:
    mask = np.random.default_rng(4).random(shape) < 0.07
    mask.flat[0] = True  # a pixel at the corner: the window cut by the border
    want = ndimage.maximum_filter(mask.view(np.uint8), size=2 * reach + 1) > 0
    np.testing.assert_array_equal(dilate_square(mask, reach), want)
