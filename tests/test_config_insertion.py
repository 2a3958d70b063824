"""[insertion] (issue #16): the names and defaults of the issue, the derived target, and every
bad input refused in one line naming the key (exit 2 through the CLI)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from fvs_rsi.config import ConfigError, InsertionConfig, Settings, TargetConfig, load_settings


def _load(tmp_path: Path, text: str) -> Settings:
    path = tmp_path / "cell.toml"
    path.write_text(text)
    return load_settings(path)


def test_defaults_are_the_issues() -> None:
    c = InsertionConfig()
    assert not c.enabled
    assert (c.tool.x, c.tool.y, c.tool.z, c.tool.a, c.tool.b, c.tool.c) == (0, 0.15, 0, 0, 0, 0)
    assert (c.tool_radius_m, c.standoff_m, c.depth_m, c.speed_m_s, c.dwell_s) == (
        0.008, 0.6, 0.05, 0.02, 1.0,
    )  # fmt: skip
    assert (c.aligned_mm, c.aligned_deg, c.aligned_s) == (0.5, 0.2, 0.5)
    assert (c.max_lateral_mm, c.max_axis_deg) == (2.0, 0.5)
    assert c.blind_max_m is None and c.blind_limit_m == pytest.approx(0.65)


def test_the_lock_defaults_fit_the_aligned_band_and_the_abort() -> None:
    # docs/insertion.md, "Lock": 3 standard errors inside the aligned band; the noisiest window
    # that can lock (0.15 mm x sqrt(40) = 0.95 mm a frame) under half the outlier cap.
    c = InsertionConfig()
    assert (c.lock_frames, c.lock_max_frames) == (10, 40)
    assert (c.lock_error_mm, c.lock_error_deg, c.lock_outlier_mm) == (0.15, 0.05, 2.0)


def test_every_wait_is_bounded_by_default() -> None:
    # Approach and lock: about 4x the longest measured (docs/insertion.md, "Bounded waits").
    c = InsertionConfig()
    assert (c.approach_timeout_s, c.lock_timeout_s, c.stall_timeout_s) == (240.0, 120.0, 5.0)


def test_the_default_tool_and_standoff_give_exactly_the_papers_target(tmp_path: Path) -> None:
    s = _load(tmp_path, "[insertion]\nenabled = true\n")
    assert s.target == TargetConfig(x=0.0, y=0.15, z=0.6, b=0.0, c=0.0)
    assert _load(tmp_path, "[insertion]\nenabled = true\nstandoff_m = 0.5\n").target.z == 0.5


def test_a_tilted_tool_points_the_target_along_its_axis(tmp_path: Path) -> None:
    s = _load(tmp_path, "[insertion]\nenabled = true\ntool = { y = 0.1, b = 5.0, c = -3.0 }\n")
    ins = s.insertion
    t = ins.tool_matrix()
    goal = t[:3, 3] + ins.standoff_m * t[:3, 2]
    assert (s.target.x, s.target.y, s.target.z) == pytest.approx(tuple(goal), abs=1e-12)
    assert (s.target.b, s.target.c) == pytest.approx((5.0, -3.0), abs=1e-9)


def test_an_explicit_target_is_accepted_only_when_it_agrees(tmp_path: Path) -> None:
    agree = "[insertion]\nenabled = true\n[target]\nx = 0.0\ny = 0.15\nz = 0.6\n"
    assert _load(tmp_path, agree).target.z == 0.6
    with pytest.raises(ConfigError, match=r"target: an explicit \[target\] disagrees"):
        _load(tmp_path, "[insertion]\nenabled = true\n[target]\nz = 0.7\n")
    # Without the task, [target] is the servo's goal as before.
    assert _load(tmp_path, "[target]\nz = 0.7\n").target.z == 0.7


@pytest.mark.parametrize(
    ("lines", "key", "unit"),
    [
        ("depth_m = 0.0", "insertion.depth_m", "m"),
        ("depth_m = -0.01", "insertion.depth_m", "m"),
        ("speed_m_s = 0.0", "insertion.speed_m_s", "m/s"),
        ("speed_m_s = -1.0", "insertion.speed_m_s", "m/s"),
        ("speed_m_s = 0.06", "insertion.speed_m_s", "m/s is above [control] v_max"),
        ("tool_radius_m = 0.02", "insertion.tool_radius_m", "does not fit the hole"),
        ("tool_radius_m = 0.0", "insertion.tool_radius_m", "m"),
        ("standoff_m = 0.3", "insertion.standoff_m", "below its minimum range plus margin"),
        ("standoff_m = 0.0", "insertion.standoff_m", "m"),
        ("dwell_s = -1.0", "insertion.dwell_s", "s"),
        ("aligned_mm = 3.0", "insertion", "aligned_mm (3 mm) must not exceed max_lateral_mm"),
        ("aligned_deg = 0.6", "insertion", "aligned_deg (0.6 deg) must not exceed max_axis_deg"),
        ("max_axis_deg = 90.0", "insertion.max_axis_deg", "deg"),
        ("blind_max_m = -0.1", "insertion.blind_max_m", "m"),
        (
            "tool_radius_m = 0.015\nmax_lateral_mm = 5.0",
            "insertion.max_lateral_mm",
            "5 mm is not below the clearance 5 mm",
        ),
        ("approach_timeout_s = 0.0", "insertion.approach_timeout_s", "s"),
        ("lock_timeout_s = -1.0", "insertion.lock_timeout_s", "s"),
        ("stall_timeout_s = 0.0", "insertion.stall_timeout_s", "s"),
        ("lock_timeout_s = 0.5", "insertion", "lock_timeout_s (0.5 s) must exceed aligned_s"),
        (
            "lock_frames = 30\nlock_timeout_s = 0.9",
            "insertion.lock_timeout_s",
            "too short for lock_frames 30 at [vision] fps 30 (1 s of frames)",
        ),
        (
            "lock_frames = 20\nlock_max_frames = 15",
            "insertion",
            "lock_max_frames (15) must not be below lock_frames (20)",
        ),
        ("lock_max_frames = 2000", "insertion.lock_max_frames", "less than or equal to 1000"),
        ("lock_error_mm = 0.0", "insertion.lock_error_mm", "mm"),
        (
            "lock_error_mm = 0.2",
            "insertion",
            "lock_error_mm (0.2 mm) must not exceed aligned_mm / 3",
        ),
        ("lock_error_deg = -1.0", "insertion.lock_error_deg", "deg"),
        (
            "lock_error_deg = 0.1",
            "insertion",
            "lock_error_deg (0.1 deg) must not exceed aligned_deg / 3",
        ),
        ("lock_outlier_mm = 0.0", "insertion.lock_outlier_mm", "mm"),
        (
            "lock_outlier_mm = 3.0",
            "insertion",
            "lock_outlier_mm (3 mm) must not exceed max_lateral_mm (2 mm)",
        ),
        (
            "lock_max_frames = 200",
            "insertion",
            "lock_error_mm x sqrt(lock_max_frames) (2.12 mm) must not exceed lock_outlier_mm / 2",
        ),
        ("tool = { y = 3.0 }", "insertion.tool.y", "m"),
        ("speed = 0.01", "insertion.speed", "unknown key"),
    ],
)
def test_bad_values_name_the_key(tmp_path: Path, lines: str, key: str, unit: str) -> None:
    with pytest.raises(ConfigError) as err:
        _load(tmp_path, f"[insertion]\nenabled = true\n{lines}\n")
    message = str(err.value)
    assert "\n" not in message and f"{key}" in message and unit in message


@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("[insertion]\nenabled = true\ndepth_m = 0.0\n", "insertion.depth_m"),
        # Loads with the task off; --insert turns it on and the cross-checks run then.
        ("[insertion]\nspeed_m_s = 0.06\n", "insertion.speed_m_s"),
    ],
)
def test_a_bad_insertion_key_exits_2_with_one_line(tmp_path: Path, text: str, key: str) -> None:
    path = tmp_path / "cell.toml"
    path.write_text(text)
    r = subprocess.run(
        [sys.executable, "-m", "fvs_rsi", "demo", "--insert", "--config", str(path)],
        capture_output=True, text=True, timeout=60, cwd=tmp_path,
    )  # fmt: skip
    assert r.returncode == 2
    assert key in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
