"""fvs_rsi.scan.plots: both figures are written and sized for the grid."""

import numpy as np
from PIL import Image

from fvs_rsi.scan.attempts import ViewpointResult
from fvs_rsi.scan.grid import Grid
from fvs_rsi.scan.plots import plot_scan
from fvs_rsi.scan.recommend import recommend


def test_figures_are_written(tmp_path) -> None:
    grid = Grid((0.3, 0.6, 0.9), (0.0, 0.15), (-10.0, 0.0, 10.0), (0.0, 10.0))
    found = np.random.default_rng(1).integers(0, 11, int(np.prod(grid.shape)))
    results = [
        ViewpointResult(vp, 10, int(k), None, None, None, None, None, None)
        for vp, k in zip(grid.viewpoints(), found, strict=True)
    ]
    rec = recommend(grid, results, 0.5)
    paths = plot_scan(tmp_path, grid, results, rec, 0.5, "test")
    assert [p.name for p in paths] == ["viewpoints.png", "success_rate.png"]
    sizes = []
    for p in paths:
        with Image.open(p) as img:
            assert img.format == "PNG"
            sizes.append(img.size)
            # not blank: a figure has many colours
            assert len(img.convert("RGB").getcolors(1 << 20) or ()) > 50
    (w, h), _ = sizes
    assert w > h  # three θ columns, two φ rows of panels
