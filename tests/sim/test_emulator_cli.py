"""fvs-rsi-emulator / python -m sim: flags, exit codes, the --summary JSON and --trajectory CSV.
The sensor is a thread with a blocking loopback socket (the CLI runs its own event loop)."""

from __future__ import annotations

import csv
import json
import socket
import threading
from pathlib import Path

import pytest

from fvs_rsi.protocol import CartesianPose, ProtocolError, SensorAnswer, build_sen, parse_rob
from fvs_rsi.protocol.ethernet_config import render_ethernet_config, service_config
from sim.emulator_cli import main
from sim.trajectory import COLUMNS

SUMMARY_KEYS = {
    "cycles", "answered", "late", "max_consecutive_late", "invalid", "stopped", "stop_reason",
    "rtt_us", "send_jitter_us", "final_pose", "final_axes", "max_step_mm", "max_step_deg",
}  # fmt: skip


class ThreadSensor:
    def __init__(self, answers: bool = True) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.port = self.sock.getsockname()[1]
        self.answers = answers
        self.received = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, daemon=True)

    def _serve(self) -> None:
        zero = CartesianPose(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        while not self._stop.is_set():
            try:
                data, addr = self.sock.recvfrom(65536)
            except TimeoutError:
                continue
            self.received += 1
            if self.answers:
                try:
                    ipoc = parse_rob(data).ipoc
                except ProtocolError:
                    continue
                self.sock.sendto(build_sen(SensorAnswer(ipoc, zero), "ImFree"), addr)

    def __enter__(self) -> ThreadSensor:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(2.0)
        self.sock.close()


def test_short_run_writes_summary_and_trajectory(tmp_path: Path, capsys):
    summary_path, traj_path = tmp_path / "s.json", tmp_path / "t.csv"
    with ThreadSensor() as sensor:
        rc = main([
            "--sensor", f"127.0.0.1:{sensor.port}", "--cycles", "50", "--start=1400,0,1200,0,0,0",
            "--summary", str(summary_path), "--trajectory", str(traj_path),
        ])  # fmt: skip
    assert rc == 0
    out = capsys.readouterr().out
    assert "LowerLim X,Y,Z = -500, -500, -500 mm" in out and "MaxRotAngle = 45 deg" in out
    summary = json.loads(summary_path.read_text())
    assert set(summary) >= SUMMARY_KEYS
    assert (
        summary["cycles"] == 50 and summary["stopped"] is False and summary["stop_reason"] is None
    )
    assert set(summary["rtt_us"]) == {"p50", "p99", "p999", "max"}
    assert set(summary["send_jitter_us"]) == {"p50", "p99", "max"}
    assert summary["final_pose"] == pytest.approx([1400.0, 0.0, 1200.0, 0.0, 0.0, 0.0], abs=1e-4)
    assert len(summary["final_axes"]) == 6
    with traj_path.open() as fh:
        rows = list(csv.DictReader(fh))
    assert tuple(rows[0]) == COLUMNS and len(rows) == 50
    assert float(rows[0]["rsol_x_mm"]) == pytest.approx(1400.0)
    assert {"t_s", "ipoc", "late", "rist_x_mm", "aipos_a1_deg", "aspos_a6_deg"} <= set(rows[0])


def test_silent_sensor_exits_3_with_the_kuka_message(tmp_path: Path, capsys):
    summary_path = tmp_path / "s.json"
    with ThreadSensor(answers=False) as sensor:
        rc = main(["--sensor", f"127.0.0.1:{sensor.port}", "--timeout-budget", "20",
                   "--summary", str(summary_path), "--quiet"])  # fmt: skip
    assert rc == 3
    assert "KSS29002 Signal flow (running): Object ETHERNET1 returns error RSITimeout" in (
        capsys.readouterr().err
    )
    summary = json.loads(summary_path.read_text())
    assert summary["stopped"] is True and summary["late"] == 20


def test_rsi_config_gives_the_sensor_address(tmp_path: Path):
    with ThreadSensor() as sensor:
        cfg = tmp_path / "RSI_EthernetConfig.xml"
        cfg.write_text(render_ethernet_config(service_config("127.0.0.1", sensor.port, "ImFree")))
        rc = main(["--rsi-config", str(cfg), "--cycles", "20", "--quiet"])
        assert rc == 0 and sensor.received >= 19


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--cycles", "10"], "--sensor HOST:PORT is required"),
        (["--sensor", "127.0.0.1:9", "--start=5000,0,1000,0,0,0"], "out of reach"),
        (["--sensor", "127.0.0.1:9", "--axes=0,60,0,0,0,0"], "A2"),
        (["--sensor", "127.0.0.1:9", "--rsi-config", "/nonexistent.xml"], "file not found"),
        (["--sensor", "127.0.0.1:9", "--lower-lim-mm=1,-5,-5"], "lower_m"),
        (["--sensor", "127.0.0.1:9", "--trajectory", "/no/such/dir/t.csv"], "no directory"),
        (["--sensor", "nohost:9"], "not an IP address"),
        (["--sensor", "127.0.0.1:9", "--cycle-ms", "5"], "invalid choice"),
        (["--sensor", "127.0.0.1:9", "--tool=1,2,3"], "need 6"),
        (["--sensor", "127.0.0.1:9", "--drop-answers", "2"], "fraction"),
    ],
)
def test_bad_flags_and_unreachable_start_exit_2_with_one_clear_line(argv, message, capsys):
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_tool_and_base_flags_set_the_reported_tcp(tmp_path: Path):
    # Home puts the flange at X 1565, Z 1784 (root), frame parallel to the root. A tool 100 mm
    # along flange Z turned B = 90°, in a base shifted 100 mm along root X: X 1465, Z 1884, B 90.
    summary_path = tmp_path / "s.json"
    with ThreadSensor() as sensor:
        rc = main([
            "--sensor", f"127.0.0.1:{sensor.port}", "--axes=0,-90,90,0,0,0", "--cycles", "10",
            "--tool=0,0,100,0,90,0", "--base=100,0,0,0,0,0", "--summary", str(summary_path),
            "--quiet",
        ])  # fmt: skip
    assert rc == 0
    final = json.loads(summary_path.read_text())["final_pose"]
    assert final[:3] == pytest.approx([1465.0, 0.0, 1884.0], abs=1e-4)
    assert final[4] == pytest.approx(90.0, abs=1e-4)
