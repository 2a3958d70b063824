"""``fvs-rsi scan``: the paper's grid on the synthetic camera, bad grids, and a small scan through
RSI against the bundled emulator that never exceeds the limits."""

import csv
import itertools
import json
import math
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from fvs_rsi.cli import main
from fvs_rsi.config import ControlConfig, ScanConfig
from fvs_rsi.pose import invert, pose_to_matrix, rotation_angle_deg
from sim import paper_scenario
from tests.helpers import free_udp_port

QUIET = ["--log-level", "error"]


def rows(out: Path) -> list[dict[str, str]]:
    with (out / "scan.csv").open() as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def default_scan(tmp_path_factory) -> tuple[int, Path]:
    out = tmp_path_factory.mktemp("scan") / "out"
    # One attempt per viewpoint: the point here is the grid and the recommendation, not the
    # statistics (tests/scan/test_offline.py repeats attempts).
    return main([*QUIET, "scan", "--frames", "1", "--out", str(out)]), out


@pytest.fixture(scope="module")
def default_scan_as_run(tmp_path_factory) -> tuple[int, Path]:
    # The recommendation as a user gets it: [scan] frames = 10 attempts a viewpoint against
    # min_success 0.9. With one attempt a single chance miss (session 9: 1.2 m, l 0.3 m,
    # θ = φ = 10°, the grid's far corner, refused as doubtful) takes a whole θ row out of the box.
    out = tmp_path_factory.mktemp("scan10") / "out"
    return main([*QUIET, "scan", "--out", str(out)]), out


def test_default_grid_gives_144_rows_and_a_recommendation_in_the_papers_ranges(
    default_scan_as_run,
) -> None:
    rc, out = default_scan_as_run
    assert rc == 0
    table = rows(out)
    assert len(table) == 144
    assert {(r["d_m"], r["l_m"], r["theta_deg"], r["phi_deg"]) for r in table} == {
        (d, ll, t, p)
        for d in ("0.3", "0.6", "0.9", "1.2")
        for ll in ("0", "0.15", "0.3", "0.45")
        for t in ("-10", "0", "10")
        for p in ("-10", "0", "10")
    }
    s = json.loads((out / "summary.json").read_text())
    assert s["viewpoints"] == 144 and s["mode"] == "offline" and s["completed"] is True
    rec = s["recommended"]
    # The paper: found for 30 < d < 120 cm, -10 < θ < 10°, -10 < φ < 10°.
    assert 0.3 <= rec["d_m"][0] <= rec["d_m"][1] <= 1.2
    assert 0.0 <= rec["l_m"][0] <= rec["l_m"][1] <= 0.45
    assert rec["theta_deg"] == [-10.0, 10.0] and rec["phi_deg"] == [-10.0, 10.0]
    assert s["recommended_viewpoints"] >= 36
    assert 0.3 <= s["target"]["z"] <= 1.2
    for name in ("viewpoints.png", "success_rate.png"):
        with Image.open(out / name) as img:
            assert img.format == "PNG"


def test_viewpoints_with_the_hole_out_of_view_report_zero(default_scan) -> None:
    _, out = default_scan
    table = rows(out)
    out_of_view = [r for r in table if float(r["in_view"]) == 0.0]
    assert out_of_view  # e.g. l = 0.45 m with θ = 10° at 0.6 m, everything at 0.3 m head-on
    assert all(r["found"] == "0" and float(r["success_rate"]) == 0.0 for r in out_of_view)
    in_view = [r for r in table if float(r["in_view"]) == 1.0]
    assert sum(r["found"] == "1" for r in in_view) >= 0.9 * len(in_view)
    found = [r for r in table if r["found"] == "1"]
    assert max(float(r["position_error_max_mm"]) for r in found) < 5.0
    assert max(float(r["axis_error_max_deg"]) for r in found) < 2.0


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--d-m", "0.3,1.2,0"], "--d-m: step must be > 0 (got [0.3, 1.2, 0])"),
        (["--l-m", "0.3,1.2,-0.1"], "--l-m: step must be > 0"),
        (["--theta-deg", "10,-10,10"], "--theta-deg: empty range: min 10 > max -10"),
        (["--phi", "1,2"], "--phi-deg: need three finite values MIN,MAX,STEP, got '1,2'"),
        (["--d-m", "a,b,c"], "--d-m: not numbers: 'a,b,c'"),
        (["--d", "0.1,1.2,0.3"], "scan.d_m: d = 0.1 m is nearer than the camera's minimum range"),
        (["--d-m", "0.3,3.5,0.3"], "beyond its range 3 m"),
        (["--frames", "0"], "--frames: Input should be greater than or equal to 1"),
        (["--min-success", "1.5"], "--min-success: Input should be less than or equal to 1"),
        (["--processes", "3"], "--processes must be 1..2"),
        (["--robot-external"], "--robot-external goes with --through-rsi"),
    ],
)
def test_bad_grids_exit_2_with_one_line(tmp_path, capsys, args: list[str], message: str) -> None:
    out = tmp_path / "out"
    assert main([*QUIET, "scan", "--out", str(out), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0]
    assert err[0].startswith("fvs-rsi scan: ") and message in err[0]
    assert not out.exists()


@pytest.mark.parametrize(
    ("toml", "message"),
    [
        ("[scan]\nd_m = [0.3, 1.2, 0.0]\n", "scan.d_m: Value error, step must be > 0"),
        ("[scan]\nl_m = [0.3]\n", "scan.l_m"),
        ("[scan]\nframe = 3\n", "scan.frame: unknown key"),
        # The hole 6 m from the robot: no viewpoint is within the KR 120's 2.5 m reach.
        (
            "[vision.synthetic.hole]\nx = 6.0\nb = 90.0\nz = 1.1\n",
            "outside the robot's workspace: viewpoint d = 0.3 m, l = 0 m, theta = -10 deg, "
            "phi = -10 deg is out of reach of the KR 120 R2500 (no IK solution) "
            "(144 of 144 viewpoints refused)",
        ),
    ],
)
def test_bad_scan_config_exits_2(tmp_path, capsys, toml: str, message: str) -> None:
    cfg = tmp_path / "scan.toml"
    cfg.write_text(toml)
    assert main([*QUIET, "scan", "--config", str(cfg), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]
    assert not (tmp_path / "o").exists()


# -- through RSI ---------------------------------------------------------------------------------
FAST = """
[control]
beta_p = 0.01   # 0.4 s exponential tail instead of the paper's 4 s: a short test
beta_r = 0.01

[scan]
d_m = [0.8, 0.9, 0.1]
l_m = [0.0, 0.0, 0.1]
theta_deg = [0.0, 0.0, 10.0]
phi_deg = [0.0, 10.0, 10.0]
frames = 3
"""


def camera_steps(trajectory: Path) -> tuple[np.ndarray, np.ndarray]:
    """Per-cycle camera translation (mm) and rotation (deg) from the emulator's RSol."""
    mount = paper_scenario.mount_matrix()
    with trajectory.open() as fh:
        poses = [
            pose_to_matrix(*(float(r[f"rsol_{k}_mm"]) * 1e-3 for k in "xyz"),
                           *(float(r[f"rsol_{k}_deg"]) for k in "abc")) @ mount
            for r in csv.DictReader(fh)
        ]  # fmt: skip
    rel = [invert(a) @ b for a, b in itertools.pairwise(poses)]
    mm = np.array([np.linalg.norm(r[:3, 3]) * 1e3 for r in rel])
    deg = np.array([rotation_angle_deg(r[:3, :3]) for r in rel])
    return mm, deg


def test_through_rsi_scans_a_small_grid_within_the_limits(tmp_path) -> None:
    cfg = tmp_path / "fast.toml"
    cfg.write_text(FAST)
    out = tmp_path / "out"
    assert main([*QUIET, "scan", "--through-rsi", "--config", str(cfg), "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["mode"] == "through-rsi" and s["completed"] is True and s["problem"] is None
    assert s["viewpoints"] == 4 and s["emulator_exit_code"] == 0
    assert s["hole_localisation_error_mm"] < 3.0 and s["hole_localisation_error_deg"] < 0.5
    # Arrived = |e| <= settle_m (2 mm) against the localised hole: within 2 mm of the viewpoint
    # and, with p2 one axis_length (0.1 m) along the axis, atan(2/100) = 1.15° of its axis;
    # against the truth, plus the localisation's own error: its centre, and its axis swinging
    # the viewpoint about the hole by up to d·angle (and the summary's 0.01 rounding).
    settle_m, axis_m = ScanConfig().settle_m, ControlConfig().axis_length
    swing_mm = 0.9e3 * math.radians(s["hole_localisation_error_deg"])
    assert s["arrival_error_mm"]["max"] <= (
        settle_m * 1e3 + s["hole_localisation_error_mm"] + swing_mm + 0.02
    )
    assert s["arrival_error_deg"]["max"] <= (
        math.degrees(math.atan(settle_m / axis_m)) + s["hole_localisation_error_deg"] + 0.02
    )
    table = rows(out)
    assert [(r["d_m"], r["phi_deg"]) for r in table] == [
        ("0.8", "0"), ("0.8", "10"), ("0.9", "0"), ("0.9", "10")
    ]  # fmt: skip
    assert all(r["attempts"] == "3" for r in table)
    assert sum(int(r["found"]) for r in table) >= 11  # the hole is in plain view everywhere
    assert all(float(r["position_error_max_mm"]) < 3.0 for r in table)
    # Never faster than the servo's limits, as the robot was told to move (RSol).
    ctl = ControlConfig()
    mm, deg = camera_steps(out / "emulator_trajectory.csv")
    wire_mm, wire_deg = 1e-3, 1e-3  # the CSV's 4 decimals
    assert mm.max() <= ctl.v_max * ctl.cycle_s * 1e3 + wire_mm
    assert deg.max() <= ctl.w_max * ctl.cycle_s + wire_deg
    assert mm.max() > 0.19  # it moved, at the cap for a while
    assert s["max_camera_step_mm"] <= 0.2 and s["max_camera_step_deg"] <= 0.16
    assert s["emulator_max_flange_step_mm"] <= 0.2 + wire_mm


def test_bundled_robot_refuses_a_grid_beyond_the_envelope_before_starting(tmp_path, capsys) -> None:
    # The emulator would start at the middle viewpoint (d = 0.3 m): 1.5 m is 1.2 m away.
    cfg = tmp_path / "far.toml"
    cfg.write_text(FAST.replace("d_m = [0.8, 0.9, 0.1]", "d_m = [0.3, 1.5, 1.2]"))
    out = tmp_path / "out"
    assert main([*QUIET, "scan", "--through-rsi", "--config", str(cfg), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert err[0].startswith("fvs-rsi scan: outside the robot's workspace: viewpoint d = 1.5 m")
    assert "outside the POSCORR limits -500..500 mm ([rsi.poscorr])" in err[0]
    assert not out.exists()


def start_robot_once_served(port: int, trajectory: Path, started: list) -> None:
    """The "external" robot: the emulator at the paper's start, once the service holds the port."""
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            try:
                sock.bind(("127.0.0.1", port))
            except OSError:
                break  # the service is serving
        time.sleep(0.05)
    start = ",".join(f"{v:g}" for v in paper_scenario.FLANGE_START_MM_DEG)
    started.append(
        subprocess.Popen(
            [sys.executable, "-m", "sim", "--sensor", f"127.0.0.1:{port}", f"--start={start}",
             "--duration", "60", "--trajectory", str(trajectory), "--quiet"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        )
    )  # fmt: skip


def test_external_robot_is_refused_at_its_start_before_moving(tmp_path, capsys) -> None:
    # The paper's start sees the hole from 0.9 m, 0.42 m to the side of its axis: a viewpoint
    # 0.3 m in front of the hole is about 0.53 m away along base X, beyond the +-0.5 m envelope.
    port = free_udp_port()
    hole = paper_scenario.hole_pose_config()
    cfg = tmp_path / "cell.toml"
    cfg.write_text(
        FAST.replace("d_m = [0.8, 0.9, 0.1]", "d_m = [0.3, 0.3, 0.1]")
        + f"""
[rsi]
host = "127.0.0.1"
port = {port}
allowed_robots = ["127.0.0.1"]

[camera.mount]
x = 0.08
b = 90.0

[vision]
source = "synthetic"

[vision.synthetic.hole]
"""
        + "".join(f"{k} = {getattr(hole, k)!r}\n" for k in "xyzabc")
    )
    trajectory = tmp_path / "robot.csv"
    started: list = []
    robot = threading.Thread(target=start_robot_once_served, args=(port, trajectory, started))
    robot.start()
    args = [*QUIET, "scan", "--through-rsi", "--robot-external", "--config", str(cfg)]
    try:
        assert main([*args, "--out", str(tmp_path / "out"), "--connect-timeout", "20"]) == 2
    finally:
        robot.join()
        assert started[0].wait(10) == 0  # the robot was told Stop = 1 and left cleanly
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert last.startswith("fvs-rsi scan: outside the robot's workspace: viewpoint d = 0.3 m")
    assert "needs a correction of" in last and "in X, outside the POSCORR limits" in last
    mm, deg = camera_steps(trajectory)
    assert len(mm) > 50 and mm.max() < 1e-6 and deg.max() < 1e-6  # served, never moved


def test_no_robot_ends_the_scan_with_the_reason(tmp_path) -> None:
    cfg = tmp_path / "cell.toml"
    cfg.write_text(
        f'[rsi]\nhost = "127.0.0.1"\nport = {free_udp_port()}\n[vision]\nsource = "synthetic"\n'
    )
    out = tmp_path / "out"
    args = ["scan", "--through-rsi", "--robot-external", "--config", str(cfg), "--out", str(out)]
    assert main([*QUIET, *args, "--connect-timeout", "0.5"]) == 1
    s = json.loads((out / "summary.json").read_text())
    assert s["completed"] is False and s["viewpoints"] == 0 and s["recommended"] is None
    assert s["problem"] == "no RSI packets from the robot within 0.5 s"
    assert rows(out) == []
