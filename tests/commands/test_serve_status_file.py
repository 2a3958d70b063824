"""``fvs-rsi serve --status-file`` (and $FVS_STATUS_FILE, what the image's HEALTHCHECK reads):
a real process that keeps the file fresh while it serves, and a clear exit 2 when it cannot."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from fvs_rsi.service.runner import SUMMARY_PERIOD_S


def serve(tmp_path: Path, env: dict[str, str]) -> subprocess.Popen:
    cfg = tmp_path / "cell.toml"
    cfg.write_text('[rsi]\nhost = "127.0.0.1"\nport = 0\n')
    return subprocess.Popen(
        [sys.executable, "-m", "fvs_rsi", "serve", "--no-vision", "--config", str(cfg)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        env={**os.environ, **env},
    )


def test_the_status_file_is_rewritten_every_second_while_serving(tmp_path: Path) -> None:
    path = tmp_path / "status.json"
    proc = serve(tmp_path, {"FVS_STATUS_FILE": str(path)})
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and "state" not in _read(path):
            time.sleep(0.1)
        first = _read(path)
        assert first["state"] == "waiting" and first["cycles"] == 0  # no robot talks yet
        mtime_ns = path.stat().st_mtime_ns
        time.sleep(2.5 * SUMMARY_PERIOD_S)
        assert path.stat().st_mtime_ns > mtime_ns
    finally:
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(30) == 0


def test_a_status_file_that_cannot_be_written_is_one_line_and_exit_2(tmp_path: Path) -> None:
    proc = serve(tmp_path, {"FVS_STATUS_FILE": str(tmp_path / "missing" / "status.json")})
    _, err = proc.communicate(timeout=30)
    assert proc.returncode == 2
    lines = err.decode().strip().splitlines()
    assert len(lines) == 1 and "status.json" in lines[0], lines


def _read(path: Path) -> dict:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
