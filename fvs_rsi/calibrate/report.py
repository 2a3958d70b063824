"""What a calibration produced, judged and written: summary.json, mount.toml, the residual plot."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from fvs_rsi.calibrate.mount_io import matrix_pose_config, mount_toml
from fvs_rsi.calibrate.solve import MAX_CONDITION, Calibration, describe_direction
from fvs_rsi.pose import invert, matrix_to_pose, rotation_angle_deg

# A calibration whose residuals exceed these is refused: the D435 measures the hole's centre to
# about 1 mm and its axis to a few tenths of a degree at 0.45–0.9 m; several times that means
# the views disagree (a moving robot, wrong capture times, a hole that is not the same one).
MAX_RMS_POINT_MM = 3.0
MAX_RMS_AXIS_DEG = 1.0


def problems(cal: Calibration) -> list[str]:
    """Why the calibration is not good enough to use (empty: it is)."""
    out = []
    if not cal.observable:
        weak = (
            ""
            if cal.unobservable_mount_direction is None
            else f" ({describe_direction(cal.unobservable_mount_direction)} barely observed)"
        )
        out.append(
            f"conditioning too poor: condition {cal.condition:.3g} > {MAX_CONDITION:g}{weak}; "
            "use more poses, spread in tilt"
        )
    if cal.rms_point_mm > MAX_RMS_POINT_MM:
        out.append(
            f"residuals too poor: rms point {cal.rms_point_mm:.2f} mm > {MAX_RMS_POINT_MM:g} mm"
        )
    if cal.rms_axis_deg > MAX_RMS_AXIS_DEG:
        out.append(
            f"residuals too poor: rms axis {cal.rms_axis_deg:.3f} deg > {MAX_RMS_AXIS_DEG:g} deg"
        )
    return out


def pose_dict(t: np.ndarray) -> dict[str, float]:
    values = matrix_to_pose(t)
    return {k: round(v, 6) + 0.0 for k, v in zip("xyzabc", values, strict=True)}


def summary_dict(cal: Calibration, truth_mount: np.ndarray | None, **extra: Any) -> dict[str, Any]:
    out: dict[str, Any] = {
        "mount": pose_dict(cal.t_tcp_cam),
        "rms_point_mm": round(cal.rms_point_mm, 4),
        "rms_axis_deg": round(cal.rms_axis_deg, 4),
        "observations": int(cal.point_residuals_mm.size),
        "outliers": cal.outliers,
        "condition": round(cal.condition, 3),
        "singular_values": [round(float(v), 4) for v in cal.singular_values],
        "hole_base": {
            "centre_m": [round(float(v), 6) for v in cal.hole_centre_base_m],
            "axis": [round(float(v), 6) for v in cal.hole_axis_base],
        },
        "problems": problems(cal),
    }
    if truth_mount is not None:
        err = invert(truth_mount) @ cal.t_tcp_cam
        out["truth_error_mm"] = round(float(np.linalg.norm(err[:3, 3])) * 1e3, 4)
        out["truth_error_deg"] = round(rotation_angle_deg(err[:3, :3]), 4)
    out.update(extra)
    return out


def write_outputs(out_dir: Path, cal: Calibration, summary: dict[str, Any], plots: bool) -> None:
    """summary.json always; mount.toml only for a calibration without problems."""
    (out_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    if not summary["problems"]:
        comment = (
            f"fvs-rsi calibrate: {summary['observations']} observations, rms "
            f"{cal.rms_point_mm:.2f} mm / {cal.rms_axis_deg:.3f} deg, condition {cal.condition:.1f}"
        )
        (out_dir / "mount.toml").write_text(mount_toml(matrix_pose_config(cal.t_tcp_cam), comment))
    if plots:
        plot_residuals(out_dir / "residuals.png", cal)


def plot_residuals(path: Path, cal: Calibration) -> None:
    """Each observation's point and axis residual, in the order taken, with the rms and the
    refusal limits."""
    fig = Figure(figsize=(9, 5.5))
    FigureCanvasAgg(fig)
    top, bottom = fig.subplots(2, 1, sharex=True)
    index = np.arange(cal.point_residuals_mm.size)
    for ax, values, rms, limit, unit in (
        (top, cal.point_residuals_mm, cal.rms_point_mm, MAX_RMS_POINT_MM, "mm"),
        (bottom, cal.axis_residuals_deg, cal.rms_axis_deg, MAX_RMS_AXIS_DEG, "deg"),
    ):
        ax.plot(index, values, "o", markersize=3)
        ax.axhline(rms, color="tab:green", label=f"rms {rms:.3g} {unit}")
        ax.axhline(limit, color="tab:red", linestyle="--", label=f"limit (rms) {limit:g} {unit}")
        ax.set_ylabel(f"residual ({unit})")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right")
    top.set_title("calibration: residuals of the hole's centre (top) and axis (bottom) in BASE")
    bottom.set_xlabel("observation (in the order taken)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
