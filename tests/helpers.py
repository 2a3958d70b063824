"""Fixtures shared across test modules: the paper's settings, robot packets, what the camera sees.

Tests import from here, never from one another (a test module's tables belong to it).
"""

from __future__ import annotations

import socket
import subprocess
import sys
from pathlib import Path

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
