"""``fvs-rsi serve`` as a user runs it: a real process, a real socket, real signals."""

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from fvs_rsi.protocol.sen import parse_sen
from tests.helpers import descendants, run_serve, still_running_after
from tests.reliability.serve_process import write_paper_config

ROB = (
    b'<Rob Type="KUKA"><RIst X="1400.0" Y="0.0" Z="1200.0" A="0.0" B="0.0" C="0.0"/>'
    b'<Delay D="0"/><IPOC>%d</IPOC></Rob>'
)


def start_serve(
    tmp_path: Path, extra: str = "", args: tuple[str, ...] = ()
) -> tuple[subprocess.Popen, tuple[str, int]]:
    """``serve --no-vision`` on a loopback port (``extra``: more config, ``args``: more flags),
    once it says it serves; returns the process and its address."""
    cfg = tmp_path / "cell.toml"
    cfg.write_text(f'[rsi]\nhost = "127.0.0.1"\nport = 0\n{extra}\n[safety]\nstop_cycles = 5\n')
    proc = subprocess.Popen(
        [sys.executable, "-m", "fvs_rsi", "serve", "--no-vision", "--config", str(cfg), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )
    assert proc.stdout is not None
    deadline = time.monotonic() + 30
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        event = json.loads(line)
        if event["event"] == "serving":
            host, port = event["address"].rsplit(":", 1)
            return proc, (host, int(port))
    proc.kill()
    raise AssertionError(
        f"serve did not start: {proc.stderr.read().decode() if proc.stderr else ''}"
    )


def test_sigterm_answers_stop_then_exits_zero(tmp_path: Path) -> None:
    proc, addr = start_serve(tmp_path)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.settimeout(1.0)
    try:
        answers = []
        for k in range(20):
            sock.sendto(ROB % (100 + k), addr)
            answers.append(parse_sen(sock.recv(2048)))
            time.sleep(0.004)
        assert [a.ipoc for a in answers] == [str(100 + k) for k in range(20)]
        assert all(not a.stop and a.rkorr.x_mm == 0.0 for a in answers)  # no camera: no motion
        proc.send_signal(signal.SIGTERM)
        stops = []
        k = 200
        while proc.poll() is None and k < 400:
            sock.sendto(ROB % k, addr)
            with contextlib.suppress(TimeoutError):
                stops.append(parse_sen(sock.recv(2048)))
            k += 1
            time.sleep(0.004)
        assert proc.wait(10) == 0
        stopped = [a for a in stops if a.stop]
        assert len(stopped) >= 5
        assert all(a.rkorr.x_mm == 0.0 and a.estr for a in stopped)
    finally:
        sock.close()
        if proc.poll() is None:
            proc.kill()
    out = proc.stdout.read().decode() if proc.stdout else ""
    final = [json.loads(line) for line in out.splitlines() if '"stopped"' in line]
    assert final and final[-1]["packets"] >= 25


def test_packets_from_other_addresses_are_dropped(tmp_path: Path) -> None:
    proc, addr = start_serve(tmp_path, 'allowed_robots = ["127.0.0.2"]')
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.settimeout(0.3)
    try:
        sock.sendto(ROB % 1, addr)
        try:
            sock.recv(2048)
            raise AssertionError("a packet from 127.0.0.1 was answered")
        except TimeoutError:
            pass
    finally:
        sock.close()
        proc.send_signal(signal.SIGINT)
        assert proc.wait(10) == 0
    out = proc.stdout.read().decode() if proc.stdout else ""
    final = [json.loads(line) for line in out.splitlines() if '"stopped"' in line]
    assert final[-1]["dropped_not_allowed"] == 1


def test_bad_config_exits_2_naming_the_key(tmp_path: Path) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[control]\nv_max = -1.0\n")
    r = subprocess.run(
        [sys.executable, "-m", "fvs_rsi", "serve", "--config", str(cfg)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert r.returncode == 2
    assert "control.v_max" in r.stderr and str(cfg) in r.stderr
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_port_in_use_is_a_clear_error(tmp_path: Path) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as busy:
        busy.bind(("127.0.0.1", 0))
        port = busy.getsockname()[1]
        # With the camera on: a port that cannot be had must not leave a worker process behind
        # (it used to start first, and its orphan printed a traceback once the service had gone).
        toml = f'[rsi]\nhost = "127.0.0.1"\nport = {port}\n[vision]\nsource = "synthetic"\n'
        r = run_serve(tmp_path, toml)
    assert r.returncode == 2
    assert r.stderr == f"fvs-rsi serve: cannot serve on 127.0.0.1:{port}: Address already in use\n"


def test_default_host_without_allowed_robots_refuses_to_start(tmp_path: Path) -> None:
    r = run_serve(tmp_path, "[safety]\nstop_cycles = 5\n", "--no-vision")
    assert r.returncode == 2
    assert "[rsi] allowed_robots" in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_synthetic_camera_for_any_robot_refuses_to_start(tmp_path: Path) -> None:
    r = run_serve(tmp_path, '[rsi]\nallowed_robots = ["*"]\n[vision]\nsource = "synthetic"\n')
    assert r.returncode == 2
    assert "simulated_camera_with_real_robot" in r.stderr and "Traceback" not in r.stderr


def test_realsense_without_a_camera_exits_2_in_one_line(tmp_path: Path) -> None:
    from fvs_rsi.vision.devices import list_realsense

    if list_realsense():
        return  # a camera is plugged in: nothing to refuse
    r = run_serve(tmp_path, '[rsi]\nhost = "127.0.0.1"\nport = 0\n')
    assert r.returncode == 2
    assert "RealSense camera" in r.stderr and "--no-vision" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_missing_config_file_names_it_and_in_a_container_the_mount(tmp_path: Path) -> None:
    import os

    missing = tmp_path / "cell.toml"
    cmd = [sys.executable, "-m", "fvs_rsi", "serve"]
    env = {k: v for k, v in os.environ.items() if not k.startswith("FVS_")}
    r = subprocess.run(
        [*cmd, "--config", str(missing)], capture_output=True, text=True, timeout=60, env=env
    )
    assert r.returncode == 2
    assert r.stderr.strip() == f"fvs-rsi serve: config file {missing} not found"
    env.update(FVS_CONTAINER="1", FVS_CONFIG="/etc/fvs-rsi/config.toml")
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=60, env=env)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert lines[0] == "fvs-rsi serve: config file /etc/fvs-rsi/config.toml not found"
    assert lines[1].endswith(
        "docker run --network host -v /path/to/cell.toml:/etc/fvs-rsi/config.toml:ro fvs-rsi serve"
    )


@pytest.mark.parametrize("session", ["service", "own"])
def test_a_killed_serve_leaves_no_process_behind(tmp_path: Path, session: str) -> None:
    # SIGKILL (docker kill, the OOM killer, kill -9): no handler, no atexit, no daemon clean-up.
    # "own": the worker in a session of its own, where a kill of the process group misses it.
    cfg = write_paper_config(tmp_path / "cell.toml", 0)
    text = cfg.read_text().replace("[vision]\n", f'[vision]\nworker_session = "{session}"\n', 1)
    cfg.write_text(text)
    proc = subprocess.Popen(
        [sys.executable, "-m", "fvs_rsi", "serve", "--config", str(cfg)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
    )
    assert proc.stdout is not None
    started = set()
    try:
        deadline = time.monotonic() + 60
        events: list[str] = []
        while "vision worker started" not in events and time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            with contextlib.suppress(ValueError):
                events.append(json.loads(line).get("event"))
        assert "vision worker started" in events, events
        started = descendants(proc.pid)
        assert len(started) >= 2  # the camera worker and multiprocessing's resource tracker
        proc.kill()
        proc.wait(10)
        assert still_running_after(started, 1.0) == set()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(10)
        for pid in still_running_after(started, 0.0):
            os.kill(pid, signal.SIGKILL)
