"""``serve --timing-dump FILE``: every packet's stamps on exit, a late one attributed."""

import csv
import json
import signal
import socket
import time
from pathlib import Path

from tests.commands.test_serve import ROB, start_serve
from tests.helpers import run_serve


def test_the_dump_has_every_packet_and_names_what_held_a_late_one(tmp_path: Path) -> None:
    dump = tmp_path / "timing.csv"
    proc, addr = start_serve(tmp_path, args=("--timing-dump", str(dump)))
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.settimeout(2.0)
    try:
        for k in range(60):
            if k == 40:
                time.sleep(0.05)  # the robot's packet 40 comes 50 ms late
            sock.sendto(ROB % (100 + k), addr)
            sock.recv(2048)
            time.sleep(0.004)
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=30)
    finally:
        sock.close()
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err.decode()
    events = [json.loads(line) for line in out.decode().splitlines()]
    said = next(e for e in events if e["event"] == "timing dump")
    assert said["packets"] == 60 and sum(said["late"].values()) >= 1
    rows = list(csv.DictReader(dump.open()))
    assert [int(r["packet"]) for r in rows] == list(range(60))
    late = rows[40]
    assert float(late["gap_us"]) > 40_000 and late["cause"]  # "loop" or what overlapped
    for r in rows:
        parts = float(r["poll_us"]) + float(r["core_us"]) + float(r["send_us"])
        assert 0 < parts <= float(r["done_us"])


def test_a_dump_into_a_missing_directory_is_refused_in_one_line(tmp_path: Path) -> None:
    missing = tmp_path / "nowhere" / "timing.csv"
    toml = '[rsi]\nhost = "127.0.0.1"\nport = 0\n'
    proc = run_serve(tmp_path, toml, "--no-vision", "--timing-dump", str(missing))
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "--timing-dump" in proc.stderr
    assert "Traceback" not in proc.stderr
