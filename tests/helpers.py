"""Fixtures shared across test modules: the paper's settings, robot packets, what the camera sees.

Tests import from here, never from one another (a test module's tables belong to it).
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Callable
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Any

import numpy as np

from fvs_rsi.config import Settings
from fvs_rsi.pose import invert, matrix_to_pose
from fvs_rsi.protocol.messages import CartesianPose, RobotFrame
from fvs_rsi.protocol.rob import build_rob
from sim import paper_scenario

CYCLE_S = 0.004
MOUNT = paper_scenario.mount_matrix()
HOLE = paper_scenario.hole_in_base()


def paper_settings(**updates: dict[str, object]) -> Settings:
    """Defaults with the paper's camera mount; ``updates``: section name -> key/value changes."""
    s = Settings()
    s = s.model_copy(
        update={"camera": s.camera.model_copy(update={"mount": paper_scenario.CAMERA_MOUNT})}
    )
    for table, values in updates.items():
        s = s.model_copy(update={table: getattr(s, table).model_copy(update=values)})
    return s


def rob_packet(ipoc: int, t_base_tcp: np.ndarray | None, delay: int = 0) -> bytes:
    """A <Rob> datagram reporting ``t_base_tcp`` (metres) as RIst (None: no RIst)."""
    rist = None
    if t_base_tcp is not None:
        x, y, z, a, b, c = matrix_to_pose(t_base_tcp)
        rist = CartesianPose(x * 1e3, y * 1e3, z * 1e3, a, b, c)
    return build_rob(RobotFrame(ipoc=str(ipoc), rist=rist, delay=delay))


def seen(t_base_tcp: np.ndarray) -> np.ndarray:
    """T_cam_hole, exactly, with the TCP at ``t_base_tcp`` (the paper's hole and mount)."""
    return invert(t_base_tcp @ MOUNT) @ HOLE


def free_udp_port() -> int:
    """A loopback UDP port free just now (the OS picks it; a test then serves or sends there)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        return sock.getsockname()[1]


def run_serve(
    tmp_path: Path, toml: str, *flags: str, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess[str]:
    """``fvs-rsi serve FLAGS --config tmp_path/cell.toml`` (with ``toml`` in it) to its end."""
    cfg = tmp_path / "cell.toml"
    cfg.write_text(toml)
    return subprocess.run(
        [sys.executable, "-m", "fvs_rsi", "serve", *flags, "--config", str(cfg)],
        capture_output=True,
        text=True,
        timeout=60,
        env=env,
    )


def _state_and_parent(pid: int) -> tuple[str, int] | None:
    """/proc/PID/stat's state letter and parent pid; None once the process is gone."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except (FileNotFoundError, ProcessLookupError):
        return None
    fields = text[text.rindex(")") + 2 :].split()  # after "pid (comm) ": the name may hold ")"
    return fields[0], int(fields[1])


def descendants(pid: int) -> set[int]:
    """Every process now alive whose chain of parents leads to ``pid`` (from /proc)."""
    parents = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit() and (got := _state_and_parent(int(entry.name))) is not None:
            parents[int(entry.name)] = got[1]
    found: set[int] = set()
    frontier = {pid}
    while frontier:
        frontier = {child for child, parent in parents.items() if parent in frontier} - found
        found |= frontier
    return found


def running(pid: int) -> bool:
    """Alive: in /proc and not a zombie (a dead child its new parent has not reaped yet)."""
    got = _state_and_parent(pid)
    return got is not None and got[0] != "Z"


def still_running_after(pids: set[int], timeout_s: float) -> set[int]:
    """The ``pids`` still running after up to ``timeout_s`` (empty as soon as all are gone)."""
    end = time.monotonic() + timeout_s
    while (left := {pid for pid in pids if running(pid)}) and time.monotonic() < end:
        time.sleep(0.01)
    return left


def survivors_of_a_killed_parent(
    parent_main: Callable[..., None], *args: Any, timeout_s: float = 1.0
) -> set[int]:
    """Run ``parent_main(conn, *args)`` in a spawned process, which sends the pids of the
    children it started (once they run) and waits; SIGKILL it then (no handler, no atexit:
    as docker kill or the OOM killer end a process); the children still running
    ``timeout_s`` later. Every survivor is killed before this returns."""
    ctx = mp.get_context("spawn")
    conn, child_end = ctx.Pipe()
    parent = ctx.Process(target=parent_main, args=(child_end, *args))
    parent.start()
    children: set[int] = set()
    try:
        assert conn.poll(120.0), "the parent process never said its children were running"
        children = set(conn.recv())
        assert children
        os.kill(parent.pid, signal.SIGKILL)  # type: ignore[arg-type]
        parent.join(10.0)
        return still_running_after(children, timeout_s)
    finally:
        parent.kill()
        parent.join(10.0)
        for pid in still_running_after(children, 0.0):
            os.kill(pid, signal.SIGKILL)


def tell_pids(conn: Connection, pids: list[int]) -> None:
    """What a ``survivors_of_a_killed_parent`` parent does once its children run: say who
    they are, then wait to be killed."""
    conn.send(pids)
    time.sleep(600.0)
