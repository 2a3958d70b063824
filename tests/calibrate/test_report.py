"""Judging and writing a calibration: refusals say which limit, mount.toml reads back."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from fvs_rsi.calibrate.poses import calibration_viewpoints
from fvs_rsi.calibrate.report import MAX_RMS_AXIS_DEG, problems, summary_dict, write_outputs
from fvs_rsi.calibrate.solve import solve_mount
from fvs_rsi.config import load_settings
from fvs_rsi.scan.grid import Viewpoint
from tests.calibrate.test_solve import BELIEVED, TRUE_MOUNT, observe


def good():
    return solve_mount(
        observe(calibration_viewpoints(12), frames=2, sigma_mm=0.3, seed=4), BELIEVED
    )


def test_a_good_calibration_has_no_problems_and_its_mount_toml_reads_back(tmp_path: Path) -> None:
    cal = good()
    summary = summary_dict(cal, TRUE_MOUNT, poses=12)
    assert summary["problems"] == [] and summary["truth_error_mm"] < 1.0
    assert summary["observations"] == 24 and summary["poses"] == 12
    write_outputs(tmp_path, cal, summary, plots=True)
    mount = load_settings(tmp_path / "mount.toml").camera.mount
    assert np.isclose(mount.x, summary["mount"]["x"]) and np.isclose(mount.c, summary["mount"]["c"])
    assert json.loads((tmp_path / "summary.json").read_text())["mount"] == summary["mount"]
    assert (tmp_path / "residuals.png").is_file()


def test_poor_conditioning_is_refused_and_says_so(tmp_path: Path) -> None:
    vps = [Viewpoint(d, 0.0, 0.0, 0.0) for d in np.linspace(0.45, 0.9, 8)]
    cal = solve_mount(observe(vps, sigma_mm=0.3, seed=2), BELIEVED)
    found = problems(cal)
    assert len(found) == 1 and found[0].startswith("conditioning too poor: condition")
    summary = summary_dict(cal, None)
    write_outputs(tmp_path, cal, summary, plots=False)
    assert not (tmp_path / "mount.toml").exists() and "truth_error_mm" not in summary


def test_large_residuals_are_refused_and_say_which() -> None:
    cal = good()
    worse = replace(cal, axis_residuals_deg=cal.axis_residuals_deg + 2.0 * MAX_RMS_AXIS_DEG)
    assert problems(worse) == [
        f"residuals too poor: rms axis {worse.rms_axis_deg:.3f} deg > {MAX_RMS_AXIS_DEG:g} deg"
    ]
    worse = replace(cal, point_residuals_mm=cal.point_residuals_mm + 10.0)
    assert problems(worse)[0].startswith("residuals too poor: rms point")
