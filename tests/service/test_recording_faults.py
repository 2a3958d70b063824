"""``fvs-rsi serve --record FILE.mcap`` when the file cannot be had: refused before any robot is
served; when the disk fills mid-run (a real file-size limit, RLIMIT_FSIZE: the kernel refuses
the write with EFBIG as a full disk refuses it with ENOSPC), the recording stops with one
warning and the robot goes on being answered."""

import json
import queue
import resource
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

from fvs_rsi.pose import pose_to_matrix
from tests.helpers import rob_packet

START = pose_to_matrix(1.4, 0.0, 1.2, 0.0, 90.0, 0.0)
LIMIT_BYTES = 16_000


def _serve(args: list[str], cfg: Path, limit_bytes: int | None = None) -> subprocess.Popen:
    def limit() -> None:
        if limit_bytes is not None:
            resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))

    return subprocess.Popen(
        [sys.executable, "-m", "fvs_rsi", "serve", "--no-vision", "--config", str(cfg), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        preexec_fn=limit,
    )


def _config(tmp_path: Path, extra: str = "") -> Path:
    cfg = tmp_path / "cell.toml"
    cfg.write_text(f'[rsi]\nhost = "127.0.0.1"\nport = 0\n[safety]\nstop_cycles = 3\n{extra}')
    return cfg


def test_a_record_path_that_cannot_be_written_is_refused_before_serving(tmp_path: Path) -> None:
    (tmp_path / "folder.mcap").mkdir()
    for path, why in (
        (tmp_path / "missing" / "run.mcap", "No such file or directory"),
        (tmp_path / "folder.mcap", "is a folder"),
        (tmp_path / "run.bag", "name the recording *.mcap"),
    ):
        proc = _serve(["--record", str(path)], _config(tmp_path))
        out, err = proc.communicate(timeout=60)
        assert proc.returncode == 2, err
        line = err.decode().strip()
        assert line.startswith("fvs-rsi serve: ") and why in line and str(path) in line
        assert len(line.splitlines()) == 1
        assert b'"serving"' not in out


def test_a_full_disk_stops_the_recording_with_a_warning_and_serving_goes_on(
    tmp_path: Path,
) -> None:
    record = tmp_path / "run.mcap"
    cfg = _config(tmp_path, "[telemetry]\npose_rate_hz = 250.0\n")  # fill the limit quickly
    proc = _serve(["--record", str(record)], cfg, LIMIT_BYTES)
    lines: queue.Queue[dict] = queue.Queue()

    def read() -> None:
        assert proc.stdout is not None
        for raw in proc.stdout:
            lines.put(json.loads(raw))

    threading.Thread(target=read, daemon=True).start()
    events: list[dict] = []

    def next_event(timeout_s: float) -> dict | None:
        try:
            event = lines.get(timeout=timeout_s)
        except queue.Empty:
            return None
        events.append(event)
        return event

    while (event := next_event(30)) is not None and event["event"] != "serving":
        pass
    assert event is not None, proc.stderr.read().decode() if proc.stderr else ""
    host, port = event["address"].rsplit(":", 1)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as robot:
        robot.settimeout(0.5)
        ipoc, answered_after = 1000, 0
        warned_at = None
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            robot.sendto(rob_packet(ipoc, START), (host, int(port)))
            robot.recv(65536)  # every packet is answered (a timeout fails the test)
            if warned_at is not None:
                answered_after += 1
                if answered_after >= 250:  # one more second of cycles after the warning
                    break
            ipoc += 4
            time.sleep(0.004)
            while warned_at is None and (e := next_event(0)) is not None:
                if e["event"] == "recording stopped; serving goes on":
                    warned_at = ipoc
        assert warned_at is not None, "no warning that the recording stopped"
        assert answered_after >= 250
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=30) == 0
    while next_event(2) is not None:
        pass
    warnings = [e for e in events if e["event"] == "recording stopped; serving goes on"]
    assert len(warnings) == 1 and "File too large" in warnings[0]["error"]
    assert warnings[0]["level"] == "warning"
    stopped = next(e for e in events if e["event"] == "stopped")
    assert "File too large" in stopped["telemetry"]["recording_failure"]
    assert stopped["cycles"] >= 250 and stopped["send_errors"] == 0
    assert record.stat().st_size <= LIMIT_BYTES
