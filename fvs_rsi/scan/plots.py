"""The scan's figures, as PNG files (matplotlib, Agg, no pyplot state; as fvs_rsi.analysis.plots).

- viewpoints.png: like the paper's scan figure: one panel per (θ, φ) combination, every viewpoint
  a point in the d–l plane; a star where the hole was found reliably (success rate >=
  min_success), a triangle where it was found only sometimes, a grey dot where never; the
  recommended ranges drawn as a dashed box in the panels whose angles they include;
- success_rate.png: the success rate of every viewpoint as a heat map, one row per (d, l), one
  column per (θ, φ), the rate printed in each cell while they are few enough to read.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle

from fvs_rsi.scan.attempts import ViewpointResult
from fvs_rsi.scan.grid import Grid
from fvs_rsi.scan.recommend import Recommendation, reliable

_FOUND = "tab:green"
_SOMETIMES = "tab:orange"
_NEVER = "0.6"
_MAX_ANNOTATED_CELLS = 400


def plot_scan(
    out_dir: Path,
    grid: Grid,
    results: Sequence[ViewpointResult],
    recommendation: Recommendation | None,
    min_success: float,
    title: str,
) -> list[Path]:
    """Write both PNGs into ``out_dir``; ``results`` in grid order. Returns their paths."""
    return [
        _viewpoints(out_dir / "viewpoints.png", grid, results, recommendation, min_success, title),
        _heat_map(out_dir / "success_rate.png", grid, results, title),
    ]


def _viewpoints(
    path: Path,
    grid: Grid,
    results: Sequence[ViewpointResult],
    rec: Recommendation | None,
    min_success: float,
    title: str,
) -> Path:
    n_d, n_l, n_theta, n_phi = grid.shape
    fig = Figure(figsize=(2.0 + 2.6 * n_theta, 1.2 + 2.3 * n_phi), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(n_phi, n_theta, sharex=True, sharey=True, squeeze=False)
    by_index = np.array(results, dtype=object).reshape(grid.shape)
    l_vals, d_vals = np.array(grid.l_m), np.array(grid.d_m)
    pad_l = 0.5 * (np.diff(l_vals).min() if n_l > 1 else 0.1)
    pad_d = 0.5 * (np.diff(d_vals).min() if n_d > 1 else 0.1)
    for k_theta, theta in enumerate(grid.theta_deg):
        for k_phi, phi in enumerate(grid.phi_deg):
            ax = axes[k_phi, k_theta]
            cell = by_index[:, :, k_theta, k_phi]
            for marker, colour, size, pick in (
                ("o", _NEVER, 18, lambda r: r.found == 0),
                ("^", _SOMETIMES, 42, lambda r: r.found > 0 and not reliable(r, min_success)),
                ("*", _FOUND, 110, lambda r: reliable(r, min_success)),
            ):
                pts = [(r.viewpoint.l_m, r.viewpoint.d_m) for r in cell.ravel() if pick(r)]
                if pts:
                    xs, ys = zip(*pts, strict=True)
                    ax.scatter(xs, ys, marker=marker, s=size, color=colour, zorder=3)
            if (
                rec is not None
                and _inside(theta, rec.ranges["theta_deg"])
                and _inside(phi, rec.ranges["phi_deg"])
            ):
                (l0, l1), (d0, d1) = rec.ranges["l_m"], rec.ranges["d_m"]
                ax.add_patch(
                    Rectangle(
                        (l0 - 0.6 * pad_l, d0 - 0.6 * pad_d),
                        l1 - l0 + 1.2 * pad_l,
                        d1 - d0 + 1.2 * pad_d,
                        fill=False,
                        edgecolor=_FOUND,
                        linestyle="--",
                        linewidth=1.2,
                        zorder=2,
                    )
                )
            ax.set_title(f"θ = {theta:g}°, φ = {phi:g}°", fontsize=9)
            ax.set_xlim(l_vals.min() - 2 * pad_l, l_vals.max() + 2 * pad_l)
            ax.set_ylim(d_vals.min() - 2 * pad_d, d_vals.max() + 2 * pad_d)
            ax.grid(True, alpha=0.3)
            if k_phi == n_phi - 1:
                ax.set_xlabel("l (m)")
            if k_theta == 0:
                ax.set_ylabel("d (m)")
    legend = [
        Line2D([], [], marker="*", color=_FOUND, linestyle="", markersize=11,
               label=f"found (>= {min_success:.0%} of attempts)"),
        Line2D([], [], marker="^", color=_SOMETIMES, linestyle="", markersize=7,
               label="found sometimes"),
        Line2D([], [], marker="o", color=_NEVER, linestyle="", markersize=5, label="never found"),
    ]  # fmt: skip
    if rec is not None:
        legend.append(Line2D([], [], color=_FOUND, linestyle="--", label="recommended ranges"))
    fig.legend(handles=legend, loc="outside lower center", ncols=len(legend), fontsize=9)
    fig.suptitle(f"{title}: viewpoints in the d–l plane per camera angle", fontsize=11)
    fig.savefig(path)
    return path


def _inside(value: float, bounds: Sequence[float]) -> bool:
    return bounds[0] - 1e-9 <= value <= bounds[1] + 1e-9


def _heat_map(path: Path, grid: Grid, results: Sequence[ViewpointResult], title: str) -> Path:
    n_d, n_l, n_theta, n_phi = grid.shape
    rows, cols = n_d * n_l, n_theta * n_phi
    rates = np.array([r.success_rate for r in results], dtype=float).reshape(rows, cols)
    fig = Figure(figsize=(3.0 + 0.55 * cols, 1.8 + 0.3 * rows), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    image = ax.imshow(rates * 100.0, cmap="RdYlGn", vmin=0.0, vmax=100.0, aspect="auto")
    fig.colorbar(image, ax=ax, label="success rate (%)", shrink=0.8)
    if rows * cols <= _MAX_ANNOTATED_CELLS:
        for (i, j), rate in np.ndenumerate(rates):
            colour = "white" if rate < 0.2 or rate > 0.8 else "black"  # on dark red / green
            ax.text(j, i, f"{rate * 100:.0f}", ha="center", va="center", fontsize=7, color=colour)
    y_labels = [f"d {d:g}  l {ll:g}" for d in grid.d_m for ll in grid.l_m]
    x_labels = [f"θ {t:g}  φ {p:g}" for t in grid.theta_deg for p in grid.phi_deg]
    y_step = max(1, rows // 40)
    x_step = max(1, cols // 40)
    ax.set_yticks(range(0, rows, y_step), y_labels[::y_step], fontsize=8)
    ax.set_xticks(range(0, cols, x_step), x_labels[::x_step], fontsize=8, rotation=60, ha="right")
    for k in range(1, n_d):  # a line between the distances
        ax.axhline(k * n_l - 0.5, color="black", linewidth=0.8)
    for k in range(1, n_theta):  # and between the θ values
        ax.axvline(k * n_phi - 0.5, color="black", linewidth=0.8)
    ax.set_ylabel("viewpoint position: d, l (m)")
    ax.set_xlabel("camera angles: θ, φ (deg)")
    ax.set_title(f"{title}: success rate per viewpoint", fontsize=11)
    fig.savefig(path)
    return path
