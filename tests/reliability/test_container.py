"""What the container exposes: ``fvs-rsi serve`` (with its camera worker) opens no socket but
the configured RSI UDP port, listens on nothing, and the image runs as a non-root user.

The process is checked as the image's entry point runs it, through /proc: every socket any
process of the service holds is looked up in /proc/net (tests/docker/ runs the image itself).
"""

from __future__ import annotations

import os
import re
import signal
import socket
from pathlib import Path

import pytest

from tests.helpers import free_udp_port
from tests.reliability.serve_process import ServeProcess, write_paper_config

ROOT = Path(__file__).resolve().parents[2]
UNIX_ACCEPTING = 0x00010000  # __SO_ACCEPTCON in /proc/net/unix Flags: a listening socket


def process_tree(pid: int) -> list[int]:
    parents = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            parents[int(entry.name)] = int(stat.rsplit(")", 1)[1].split()[1])
    tree, frontier = [pid], [pid]
    while frontier:
        frontier = [child for child, parent in parents.items() if parent in frontier]
        tree += frontier
    return tree


def socket_inodes(pid: int) -> set[str]:
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        match = re.fullmatch(r"socket:\[(\d+)\]", target)
        if match:
            inodes.add(match.group(1))
    return inodes


def inet_sockets() -> dict[str, tuple[str, str, str]]:
    """inode -> (protocol, local address, state) for every TCP/UDP/raw socket."""
    found = {}
    for proto in ("tcp", "tcp6", "udp", "udp6", "raw", "raw6"):
        lines = Path(f"/proc/net/{proto}").read_text().splitlines()[1:]
        for line in lines:
            fields = line.split()
            found[fields[9]] = (proto, fields[1], fields[3])
    return found


def unix_sockets() -> dict[str, tuple[int, str]]:
    """inode -> (flags, path) for every unix socket."""
    found = {}
    for line in Path("/proc/net/unix").read_text().splitlines()[1:]:
        fields = line.split()
        found[fields[6]] = (int(fields[3], 16), fields[7] if len(fields) > 7 else "")
    return found


def netlink_sockets() -> set[str]:
    """Inodes of netlink sockets: kernel-to-process messages, not reachable from a network
    (librealsense watches USB hot-plug through one)."""
    lines = Path("/proc/net/netlink").read_text().splitlines()[1:]
    return {line.split()[-1] for line in lines}


def local_address(hex_address: str) -> tuple[str, int]:
    host, port = hex_address.split(":")
    packed = bytes.fromhex(host)[::-1] if len(host) == 8 else bytes.fromhex(host)
    family = socket.AF_INET if len(host) == 8 else socket.AF_INET6
    return socket.inet_ntop(family, packed), int(port, 16)


@pytest.mark.asyncio
async def test_serve_opens_only_the_rsi_port(tmp_path: Path, figures) -> None:
    port = free_udp_port()
    serve = ServeProcess(write_paper_config(tmp_path / "cell.toml", port))
    try:
        await serve.start()
        await serve.wait_for("serving")
        await serve.wait_for("vision worker started")
        pids = process_tree(serve.pid)
        assert len(pids) >= 2  # the service and its camera worker (and multiprocessing's helper)
        held = set().union(*(socket_inodes(pid) for pid in pids))
        inet, unix = inet_sockets(), unix_sockets()
        mine_inet = {inode: inet[inode] for inode in held if inode in inet}
        assert [(p, local_address(a)) for p, a, _ in mine_inet.values()] == [
            ("udp", ("127.0.0.1", port))
        ]
        listening_unix = [unix[i] for i in held if i in unix and unix[i][0] & UNIX_ACCEPTING]
        assert listening_unix == []  # only unnamed pairs (the event loop's and the log pipe)
        netlink = netlink_sockets()
        assert held <= set(inet) | set(unix) | netlink  # no packet or other socket
        serve.proc.send_signal(signal.SIGTERM)
        assert await serve.finish() == 0
    finally:
        await serve.close()
    figures.update(
        scenario="container surface: sockets of fvs-rsi serve and its camera worker",
        rejected=f"{len(pids)} processes, {len(held)} sockets: 1 UDP (the RSI port), 0 TCP, "
        f"0 listening unix, {len(held & netlink)} netlink (USB hot-plug)",
    )


def test_the_image_exposes_only_the_configured_rsi_port() -> None:
    dockerfile = (ROOT / "Dockerfile").read_text()
    example = (ROOT / "config" / "example.toml").read_text()
    port = re.search(r"^\[rsi\][^\[]*?^port\s*=\s*(\d+)", example, re.M | re.S)
    assert port is not None
    assert re.findall(r"^EXPOSE\s+(.+)$", dockerfile, re.M) == [f"{port.group(1)}/udp"]
    users = re.findall(r"^USER\s+(\S+)", dockerfile, re.M)
    assert users and users[-1] not in ("root", "0")  # the last USER is the one that runs
    assert re.search(r"useradd --system --uid (\d+)", dockerfile)
