"""``fvs-rsi calibrate``: a whole calibration against the bundled emulator (the camera truly
mounted off what the service believes), no robot (exit 1, with the reason), bad input (exit 2)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fvs_rsi.cli import main
from fvs_rsi.config import load_settings
from fvs_rsi.pose import invert, pose_to_matrix, rotation_angle_deg
from tests.helpers import free_udp_port

QUIET = ["--log-level", "error"]
TRUE_MOUNT = (0.05, -0.03, 0.08, 5.0, -3.0, 2.0)


def test_bundled_calibration_recovers_the_true_mount(tmp_path: Path) -> None:
    cfg = tmp_path / "cell.toml"
    x, y, z, a, b, c = TRUE_MOUNT
    cfg.write_text(
        '[vision]\nsource = "synthetic"\n'
        f"[vision.synthetic]\nmount = {{ x = {x}, y = {y}, z = {z}, a = {a}, b = {b}, c = {c} }}\n"
    )
    out = tmp_path / "out"
    # The command's default 15 poses (3 frames each, not 5, for time). With tilts up to 15° the
    # error was 0.65-0.99 mm on realistic frames, a coin toss at the 1 mm bound under load; with
    # the 25° poses, 0.30-0.62 mm over 5 runs at load 5-7 (calibrate/poses.py says why).
    args = [*QUIET, "calibrate", "--config", str(cfg), "--out", str(out), "--poses", "15"]
    assert main([*args, "--frames", "3"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["problems"] == [] and s["poses_reached"] == 15 and s["emulator_exit_code"] == 0
    assert s["truth_error_mm"] < 1.0 and s["truth_error_deg"] < 0.2
    assert s["condition"] < 1e3 and s["observations"] >= 10
    # mount.toml is a ready [camera] table: the config reads it back as the estimate
    mount = load_settings(out / "mount.toml").camera.mount
    estimate = mount.matrix()
    err = invert(pose_to_matrix(*TRUE_MOUNT)) @ estimate
    assert np.linalg.norm(err[:3, 3]) < 1e-3 and rotation_angle_deg(err[:3, :3]) < 0.2
    assert (out / "residuals.png").stat().st_size > 10_000


def test_no_robot_is_exit_1_with_the_reason(tmp_path: Path, capsys) -> None:
    cfg = tmp_path / "cell.toml"
    # the synthetic camera chosen explicitly: there is no RealSense here
    cfg.write_text(
        f'[rsi]\nhost = "127.0.0.1"\nport = {free_udp_port()}\n[vision]\nsource = "synthetic"\n'
    )
    out = tmp_path / "out"
    args = [*QUIET, "calibrate", "--robot-external", "--config", str(cfg), "--out", str(out)]
    assert main([*args, "--connect-timeout", "0.5"]) == 1
    s = json.loads((out / "summary.json").read_text())
    assert s["problem"] == "no RSI packets from the robot within 0.5 s"
    assert s["problems"] == ["cannot solve: need at least 3 observations (got 0)"]
    assert not (out / "mount.toml").exists()
    assert "no RSI packets" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--poses", "2"], "--poses must be 3..200"),
        (["--frames", "0"], "--frames must be 1..100"),
        (["--connect-timeout", "nan"], "--connect-timeout must be > 0"),
        (["--config", "missing.toml"], "config file missing.toml not found"),
    ],
)
def test_bad_input_is_exit_2_with_one_line(tmp_path: Path, capsys, args, message) -> None:
    rc = main([*QUIET, "calibrate", "--out", str(tmp_path / "out"), *args])
    assert rc == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1


def test_a_bad_config_key_is_exit_2(tmp_path: Path, capsys) -> None:
    cfg = tmp_path / "c.toml"
    cfg.write_text("[vision.synthetic]\nmount = { x = 0.1, q = 2.0 }\n")
    assert main([*QUIET, "calibrate", "--config", str(cfg), "--out", str(tmp_path / "o")]) == 2
    assert "vision.synthetic.mount.q: unknown key" in capsys.readouterr().err


def test_poses_out_of_the_arms_reach_are_refused_before_the_robot_starts(
    tmp_path: Path, capsys
) -> None:
    cfg = tmp_path / "c.toml"
    cfg.write_text("[vision.synthetic]\nhole = { x = 4.5, y = 0.0, z = 1.1, b = 90.0 }\n")
    out = tmp_path / "out"
    assert main([*QUIET, "calibrate", "--config", str(cfg), "--out", str(out)]) == 2
    assert "outside the robot's workspace" in capsys.readouterr().err
    assert not (out / "emulator.log").exists()
