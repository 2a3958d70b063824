import numpy as np

from fvs_rsi.vision.rim_sides import interior, rim_edges


def disk_scene(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A wall (w = 1/0.6) with a hole of radius 10 px showing a surface behind (w = 1/1.1),
    half of a ±2 px band around the rim mixed (random depths between); the hole region as
    the detector has it: everything not wall, filled."""
    v, u = np.mgrid[0:40, 0:40]
    rho = np.hypot(u - 19.5, v - 19.5)
    w = np.where(rho < 10.0, 1 / 1.1, 1 / 0.6).astype(np.float32)
    mixed = (np.abs(rho - 10.0) < 2.0) & (rng.random(w.shape) < 0.5)
    w[mixed] = (1.0 / rng.uniform(0.6, 1.1, w.shape)).astype(np.float32)[mixed]
    tol2 = np.full(w.shape, np.float32(0.004**2))
    wall = (w - 1 / 0.6) ** 2 < tol2
    return w, tol2, ~wall


def test_interior_is_the_surface_behind_and_not_the_mixed_band():
    w, tol2, region = disk_scene(np.random.default_rng(1))
    inner = interior(region, w, tol2)
    v, u = np.mgrid[0:40, 0:40]
    rho = np.hypot(u - 19.5, v - 19.5)
    assert inner[rho < 7.5].all()  # the core, clear of the band
    assert not inner[rho > 12.5].any()  # nothing of the wall
    # The interior's boundary lies inside the rim, the region's (the wall's) outside it.
    assert np.count_nonzero(inner) < np.pi * 10.0**2 < np.count_nonzero(region)


def test_edges_have_their_sides():
    w, tol2, region = disk_scene(np.random.default_rng(2))
    inner = interior(region, w, tol2)
    off_wall = region & (w > 0.0)
    u, v, unseen, side = rim_edges(region, inner, w > 0.0, off_wall)
    rho = np.hypot(u - 19.5, v - 19.5)
    assert set(np.unique(side)) == {-1, 0, 1}
    assert not unseen.any()  # every edge has depth on its hole side
    # Wall edges against mixed pixels lie outside the interior's edges against them.
    assert np.median(rho[side == 1]) > 10.0 > np.median(rho[side == -1])


def test_nothing_behind_gives_no_interior_edges():
    # Nothing behind the hole: no depth inside but the mixed pixels, which agree with no
    # surface: no interior, so the wall's edges alone (none of side -1).
    rng = np.random.default_rng(3)
    w, tol2, region = disk_scene(rng)
    v, u = np.mgrid[0:40, 0:40]
    w[(np.hypot(u - 19.5, v - 19.5) < 10.0) & (np.abs(w - 1 / 1.1) < 1e-6)] = 0.0
    inner = interior(region, w, tol2)
    *_, side = rim_edges(region, inner, w > 0.0, region & (w > 0.0))
    assert np.count_nonzero(inner & (w > 0.0)) < 5
    assert side.size > 0 and not np.any(side < 0)
