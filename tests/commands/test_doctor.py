"""`fvs-rsi doctor`: the real checks on this machine (loopback only), one line each, exit 0/1."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
from pathlib import Path

import pytest

from fvs_rsi.config import VisionConfig
from fvs_rsi.doctor.camera import camera_check
from fvs_rsi.vision.devices import RealSenseDevice, list_realsense
from tests.helpers import free_udp_port


def cell(tmp_path: Path, port: int, extra: str = "") -> Path:
    cfg = tmp_path / "cell.toml"
    cfg.write_text(
        f'[rsi]\nhost = "127.0.0.1"\nport = {port}\nrealtime_priority = 10\n{extra}\n'
        '[vision]\nsource = "synthetic"\n'
    )
    return cfg


def doctor(*args: str) -> tuple[int, dict[str, dict[str, str]]]:
    r = subprocess.run(
        [sys.executable, "-m", "fvs_rsi", "doctor", "--json", *args],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert "Traceback" not in r.stderr
    report = json.loads(r.stdout)
    assert report["ok"] is (r.returncode == 0)
    assert all(c["status"] in ("ok", "warn", "fail") for c in report["checks"])
    assert all(c["fix"] for c in report["checks"] if c["status"] != "ok")
    return r.returncode, {c["name"]: c for c in report["checks"]}


def write_robot_files(cfg: Path, out: Path) -> None:
    subprocess.run(
        [sys.executable, "-m", "fvs_rsi", "rsi-config", "--config", str(cfg), "--out", str(out)],
        check=True,
        capture_output=True,
        timeout=60,
    )


def test_a_consistent_loopback_cell_passes(tmp_path: Path) -> None:
    cfg = cell(tmp_path, free_udp_port())
    write_robot_files(cfg, tmp_path / "robot")
    rc, checks = doctor("--config", str(cfg), "--rsi-dir", str(tmp_path / "robot"))
    assert list(checks) == [
        "config", "rsi address", "rsi port", "camera", "realtime", "cpus", "robot files", "clock",
    ]  # fmt: skip
    assert checks["config"]["status"] == "ok" and "127.0.0.1" in checks["config"]["detail"]
    assert "camera synthetic" in checks["config"]["detail"]
    assert (
        checks["rsi address"]["status"] == "ok"
        and "127.0.0.1 on lo" in checks["rsi address"]["detail"]
    )
    assert checks["rsi port"]["status"] == "ok"
    assert checks["robot files"]["status"] == "ok"
    assert checks["camera"]["status"] == "warn"  # a simulated camera is never "ok" for a cell
    assert "clocksource" in checks["clock"]["detail"]
    realtime = checks["realtime"]
    if realtime["status"] == "ok":  # SCHED_FIFO 10 permitted (root here): keep-warm says auto
        assert (
            "keep-warm auto: on (SCHED_FIFO" in realtime["detail"]
            or "auto: off on one CPU" in (realtime["detail"])
        )
    else:
        assert "keep-warm auto: off without SCHED_FIFO" in realtime["detail"]
    assert rc == (1 if any(c["status"] == "fail" for c in checks.values()) else 0)


def test_a_taken_port_and_mismatched_robot_files_fail(tmp_path: Path) -> None:
    busy = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    busy.bind(("127.0.0.1", 0))
    port = busy.getsockname()[1]
    try:
        cfg = cell(tmp_path, port)
        write_robot_files(cfg, tmp_path / "robot")
        # the robot's files were written for other POSCORR limits than the config has now
        cfg.write_text(cfg.read_text() + "[rsi.poscorr]\nmax_rot_deg = 20.0\n")
        rc, checks = doctor("--config", str(cfg), "--rsi-dir", str(tmp_path / "robot"))
    finally:
        busy.close()
    assert rc == 1
    assert checks["rsi port"]["status"] == "fail" and "taken" in checks["rsi port"]["detail"]
    assert checks["robot files"]["status"] == "fail"
    assert "MaxRotAngle" in checks["robot files"]["detail"]


def test_an_invalid_config_is_one_failed_line(tmp_path: Path) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[rsi]\nport = true\n")
    rc, checks = doctor("--config", str(cfg))
    assert rc == 1
    assert checks["config"]["status"] == "fail" and "rsi.port" in checks["config"]["detail"]
    assert list(checks) == ["config", "clock"]


def test_an_unsafe_config_fails_naming_the_key(tmp_path: Path) -> None:
    cfg = tmp_path / "open.toml"
    cfg.write_text(
        '[rsi]\nhost = "0.0.0.0"\nport = 0\nallowed_robots = ["*"]\n'
        '[vision]\nsource = "synthetic"\n'
    )
    rc, checks = doctor("--config", str(cfg))  # port 0: nothing is bound on 0.0.0.0
    assert rc == 1 and "simulated_camera_with_real_robot" in checks["config"]["fix"]
    assert checks["rsi address"]["status"] == "warn"


@pytest.mark.skipif(len(list_realsense()) > 0, reason="a RealSense camera is connected")
def test_the_configured_camera_missing_fails(tmp_path: Path) -> None:
    cfg = tmp_path / "cam.toml"
    cfg.write_text('[rsi]\nhost = "127.0.0.1"\nport = 0\n[vision]\nserial = "123456789012"\n')
    rc, checks = doctor("--config", str(cfg))
    assert rc == 1
    assert checks["camera"]["status"] == "fail" and "123456789012" in checks["camera"]["detail"]
    assert checks["rsi port"]["status"] == "warn"  # port 0: the robot needs a fixed one


def test_camera_lines_for_devices_seen() -> None:
    d435_usb3 = RealSenseDevice("Intel RealSense D435", "123", "5.16.0.1", "3.2")
    d435_usb2 = RealSenseDevice("Intel RealSense D435", "456", "5.16.0.1", "2.1")
    assert camera_check(VisionConfig(), [d435_usb3]).status == "ok"
    assert (
        "serial 123 firmware 5.16.0.1 USB 3.2" in camera_check(VisionConfig(), [d435_usb3]).detail
    )
    usb2 = camera_check(VisionConfig(serial="456"), [d435_usb3, d435_usb2])
    assert usb2.status == "warn" and "needs USB 3" in usb2.fix
    assert camera_check(VisionConfig(serial="789"), [d435_usb3]).status == "fail"


def test_the_table_is_printed_without_json(tmp_path: Path) -> None:
    cfg = cell(tmp_path, free_udp_port())
    r = subprocess.run(
        [sys.executable, "-m", "fvs_rsi", "doctor", "--config", str(cfg)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert "fvs-rsi doctor" in r.stdout and "[vision] source" in r.stdout  # markup escaped
    assert r.returncode in (0, 1) and "Traceback" not in r.stderr
