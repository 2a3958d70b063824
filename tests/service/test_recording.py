"""The demo's run.mcap read back with the mcap reader: every channel with its schema, at the
configured rates, in time order, and the transforms the same as the trajectory.csv of the
same run. One real demo (emulator + synthetic camera), shared by the tests of this module."""

import itertools
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from fvs_rsi.analysis.mcap_read import read_recording, trajectory_from_recording
from fvs_rsi.analysis.trajectory_io import read_trajectory_csv
from fvs_rsi.config import TelemetryConfig, load_settings
from fvs_rsi.control.features import desired_transform
from fvs_rsi.decimator import Decimator

SCHEMAS = {
    "/tf": "foxglove.FrameTransforms",
    "/hole": "foxglove.PoseInFrame",
    "/depth": "foxglove.RawImage",
    "/depth/calibration": "foxglove.CameraCalibration",
    "/detection": "foxglove.ImageAnnotations",
    "/scene": "foxglove.SceneUpdate",
    "/servo": "fvs_rsi.Servo",
    "/rsi": "fvs_rsi.Rsi",
}
RATES = TelemetryConfig()
RATE_HZ = {
    "/tf": RATES.pose_rate_hz,
    "/hole": RATES.pose_rate_hz,
    "/servo": RATES.pose_rate_hz,
    "/rsi": RATES.pose_rate_hz,
    "/depth": RATES.image_rate_hz,
    "/depth/calibration": RATES.image_rate_hz,
    "/detection": RATES.image_rate_hz,
    "/scene": 1.0,
}
IMAGES = ("/depth", "/depth/calibration", "/detection")
FRAMES = {"tcp", "camera", "hole_measured", "hole_fused", "camera_goal", "hole_true"}


@pytest.fixture(scope="module")
def demo_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("demo")
    cfg = out / "cell.toml"
    cfg.write_text("[telemetry]\nlive_port = 0\n")  # --live on any free port: the same channels
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "fvs_rsi",
            "demo",
            "--out",
            str(out),
            "--duration",
            "12",
            "--live",
            "--config",
            str(cfg),
        ],
        capture_output=True,
        timeout=240,
    )
    assert (out / "run.mcap").is_file(), proc.stderr.decode()[-2000:]
    assert b'"live view"' in proc.stdout  # the demo served the live view while it recorded
    return out


def test_every_channel_is_recorded_with_its_schema_at_its_rate_in_time_order(
    demo_dir: Path,
) -> None:
    rec = read_recording(demo_dir / "run.mcap")
    assert {t: c.schema for t, c in rec.channels.items()} == SCHEMAS
    expected = {t: RATE_HZ[t] for t in RATE_HZ if t not in IMAGES}
    for topic, channel in rec.channels.items():
        times = np.array(channel.log_times_ns, dtype=np.int64)
        assert np.all(np.diff(times) > 0), f"{topic}: log times not increasing"
        if topic in expected:
            rate_hz = (len(times) - 1) / ((times[-1] - times[0]) * 1e-9)
            assert abs(rate_hz / expected[topic] - 1.0) <= 0.10, f"{topic}: {rate_hz:.2f} Hz"
    assert set(rec.tf[-1][1]) == FRAMES
    # An image can only be sent if the camera delivered it: on a starved machine the synthetic
    # camera renders fewer than image_rate_hz frames a second. The frames it delivered are at
    # least those whose capture times show as camera→hole_measured in /tf (sampled at 50 Hz; a
    # late pump may miss one); thinned to image_rate_hz, that many images at least must be
    # there, and never more than image_rate_hz allows.
    captures_s = sorted({f["hole_measured"][2] * 1e-9 for _, f in rec.tf if "hole_measured" in f})
    thin = Decimator(RATES.image_rate_hz)
    due = sum(thin.due(t) for t in captures_s)
    assert due > 10, "the camera delivered (almost) nothing: is the machine starved?"
    image_times = [rec.channels[topic].log_times_ns for topic in IMAGES]
    assert image_times[0] == image_times[1] == image_times[2]  # image, calibration, rim
    times = np.array(image_times[0])
    assert len(times) >= 0.9 * due, f"{len(times)} images for {due} camera frames due"
    rate_hz = (len(times) - 1) / ((times[-1] - times[0]) * 1e-9)
    assert rate_hz <= 1.1 * RATES.image_rate_hz, f"images at {rate_hz:.2f} Hz"
    assert rec.channels["/servo"].encoding == "json"


def test_the_rsi_channel_accounts_for_every_answer_in_ipoc_order(demo_dir: Path) -> None:
    rec = read_recording(demo_dir / "run.mcap")
    ipocs = [m["ipoc"] for _, m in rec.rsi]
    assert all(b > a for a, b in itertools.pairwise(ipocs))
    summary = json.loads((demo_dir / "summary.json").read_text())
    answered = sum(m["packets"] for _, m in rec.rsi)
    # Every answer is counted in the window of the next recorded cycle; only those after the
    # last one (under one pose period: 5 cycles) have no window left.
    assert 0 <= summary["service"]["packets"] - answered < 5
    late = sum(m["late"] for _, m in rec.rsi)
    assert late <= summary["late_packets"] + 1


def test_the_transforms_are_the_trajectory_csv_of_the_same_run(demo_dir: Path) -> None:
    """Each recorded /tf, turned into T_cam_hole, is the trajectory.csv row of its cycle: the
    same pose to the CSV's 10 digits, at one constant time offset (the CSV's zero)."""
    t_des = desired_transform(load_settings(None).target)
    from_mcap = trajectory_from_recording(read_recording(demo_dir / "run.mcap"), t_des)
    csv = read_trajectory_csv(demo_dir / "trajectory.csv")
    assert len(from_mcap.t_s) > 100
    # The recorded cycle where the camera moves fastest (~0.2 mm a cycle) is the one CSV row
    # with its pose; that fixes the offset between the two time axes.
    mid = int(np.argmax(from_mcap.step_mm[:-1]))
    assert from_mcap.step_mm[mid] > 0.1
    gap = np.abs(csv.hole_pose[:, :3] - from_mcap.hole_pose[mid, :3]).max(axis=1)
    row = int(np.argmin(gap))
    assert gap[row] < 1e-8 and np.sort(gap)[1] > 1e-6
    offset_s = csv.t_s[row] - from_mcap.t_s[mid]
    rows = [int(np.argmin(np.abs(csv.t_s - (t + offset_s)))) for t in from_mcap.t_s]
    assert np.abs(csv.t_s[rows] - (from_mcap.t_s + offset_s)).max() < 1e-6
    np.testing.assert_allclose(from_mcap.hole_pose[:, :3], csv.hole_pose[rows, :3], atol=1e-8)
    np.testing.assert_allclose(from_mcap.hole_pose[:, 3:], csv.hole_pose[rows, 3:], atol=1e-6)
    np.testing.assert_allclose(from_mcap.error_m, csv.error_m[rows], atol=1e-9, equal_nan=True)


def test_the_demo_plots_come_from_the_recording_and_plot_draws_them_again(
    demo_dir: Path, tmp_path: Path
) -> None:
    for name in ("errors.png", "translations.png", "rotations.png", "convergence.png"):
        assert (demo_dir / name).stat().st_size > 10_000
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "fvs_rsi",
            "plot",
            str(demo_dir / "run.mcap"),
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr.decode()
    assert sorted(p.name for p in tmp_path.glob("*.png")) == [
        "convergence.png", "errors.png", "rotations.png", "translations.png",
    ]  # fmt: skip


def test_plot_refuses_a_file_that_is_not_a_recording(tmp_path: Path) -> None:
    bad = tmp_path / "run.mcap"
    bad.write_bytes(b"not an mcap file at all")
    proc = subprocess.run(
        [sys.executable, "-m", "fvs_rsi", "plot", str(bad), "--out", str(tmp_path)],
        capture_output=True,
        timeout=60,
    )
    assert proc.returncode == 2
    err = proc.stderr.decode().strip()
    assert err.startswith("fvs-rsi plot:") and str(bad) in err and "Traceback" not in err
    assert len(err.splitlines()) == 1
