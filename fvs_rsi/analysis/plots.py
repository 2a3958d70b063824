"""The paper-style figures of a servo run, as PNG files (matplotlib, Agg, no pyplot state).

- errors.png: the distance errors e1..e5 over time (the paper's "distance errors" figure);
- translations.png: x, y, z of the hole pose in the camera frame, with the desired values;
- rotations.png: a, b, c of that pose (a is not controlled, as in the paper);
- convergence.png: the position and axis errors against the goal on a log scale, with the
  10 mm / 1° and 1 mm / 0.1° thresholds and the times they were reached.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from fvs_rsi.analysis.run_metrics import THRESHOLDS, settling_time_s
from fvs_rsi.analysis.trajectory_io import Trajectory
from fvs_rsi.pose import matrix_to_pose

_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple")


def plot_run(out_dir: Path, trajectory: Trajectory, t_des: np.ndarray, title: str) -> list[Path]:
    """Write the four PNGs into ``out_dir``; returns their paths."""
    goal_x, goal_y, goal_z, _, goal_b, goal_c = matrix_to_pose(t_des)
    t = trajectory.t_s
    paths = []

    fig, ax = _figure(f"{title}: distance errors")
    for k, colour in enumerate(_COLOURS):
        ax.plot(t, trajectory.error_m[:, k] * 1e3, color=colour, label=f"e{k + 1}")
    ax.axhline(0.0, color="black", linewidth=0.6)
    ax.set_ylabel("distance error (mm)")
    paths.append(_save(fig, ax, out_dir / "errors.png"))

    fig, ax = _figure(f"{title}: translations of the hole in the camera frame")
    for k, (name, goal) in enumerate((("x", goal_x), ("y", goal_y), ("z", goal_z))):
        ax.plot(t, trajectory.hole_pose[:, k], color=_COLOURS[k], label=name)
        ax.axhline(goal, color=_COLOURS[k], linestyle="--", linewidth=0.9, label=f"{name} desired")
    ax.set_ylabel("position (m)")
    paths.append(_save(fig, ax, out_dir / "translations.png"))

    fig, ax = _figure(f"{title}: rotations of the hole in the camera frame")
    rotation_goals: tuple[tuple[str, float | None], ...] = (
        ("a", None),
        ("b", goal_b),
        ("c", goal_c),
    )
    for k, (name, goal_deg) in enumerate(rotation_goals):
        label = f"{name} (not controlled)" if goal_deg is None else name
        ax.plot(t, trajectory.hole_pose[:, 3 + k], color=_COLOURS[k], label=label)
        if goal is not None:
            ax.axhline(
                goal, color=_COLOURS[k], linestyle="--", linewidth=0.9, label=f"{name} desired"
            )
    ax.set_ylabel("angle (deg)")
    paths.append(_save(fig, ax, out_dir / "rotations.png"))

    paths.append(_convergence(out_dir / "convergence.png", trajectory, title))
    return paths


def _convergence(path: Path, trajectory: Trajectory, title: str) -> Path:
    fig, ax = _figure(f"{title}: distance to the goal")
    t = trajectory.t_s
    ax.semilogy(t, trajectory.position_error_mm, color=_COLOURS[0], label="position error (mm)")
    ax.semilogy(t, trajectory.axis_error_deg, color=_COLOURS[3], label="axis error (deg)")
    for mm, deg, _ in THRESHOLDS:
        ax.axhline(mm, color=_COLOURS[0], linestyle=":", linewidth=0.9)
        ax.axhline(deg, color=_COLOURS[3], linestyle=":", linewidth=0.9)
        reached = settling_time_s(
            t, trajectory.position_error_mm, trajectory.axis_error_deg, mm, deg
        )
        if reached is not None:
            ax.axvline(reached, color="grey", linestyle="--", linewidth=0.9)
            ax.annotate(
                f"{mm:g} mm / {deg:g}° at {reached:.1f} s",
                (reached, mm),
                xytext=(6, 6),
                textcoords="offset points",
                fontsize=9,
            )
    ax.set_ylabel("error (log scale)")
    return _save(fig, ax, path)


def line_plot(
    path: Path,
    title: str,
    t_s: np.ndarray,
    lines: dict[str, np.ndarray],
    ylabel: str,
    log: bool = False,
) -> Path:
    """One PNG of a few time series (the insertion demo's lateral error and depth)."""
    fig, ax = _figure(title)
    for (name, values), colour in zip(lines.items(), _COLOURS, strict=False):
        ax.plot(t_s, values, color=colour, label=name)
    if log:
        ax.set_yscale("log")
    ax.set_ylabel(ylabel)
    return _save(fig, ax, path)


def _figure(title: str) -> tuple[Figure, Axes]:
    fig = Figure(figsize=(8.0, 4.5), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.set_title(title, fontsize=11)
    ax.set_xlabel("time (s)")
    ax.grid(True, alpha=0.3)
    return fig, ax


def _save(fig: Figure, ax: Axes, path: Path) -> Path:
    ax.legend(loc="best", fontsize=9, ncols=2)
    fig.savefig(path)
    return path
