"""The live view as a viewer sees it: a real WebSocket client on the running service's Foxglove
server, while a robot sends RSI packets over real UDP on loopback.

The client offers both names of the protocol, as current Foxglove and Lichtblick do: the
foxglove-sdk server speaks it as ``foxglove.sdk.v1`` (the same protocol as
``foxglove.websocket.v1``, renamed; a client offering only the old name is refused with HTTP
400, which is what viewers older than late 2025 meet)."""

import asyncio
import contextlib
import json
import socket
import struct
import time
from pathlib import Path

import pytest
import websockets

from fvs_rsi.config import RsiConfig, SafetyConfig, Settings, TelemetryConfig
from fvs_rsi.pose import pose_to_matrix
from fvs_rsi.service.app import make_service, serve_in_background
from tests.helpers import rob_packet, run_serve

TOPICS = {"/tf", "/hole", "/depth", "/depth/calibration", "/detection", "/scene", "/servo", "/rsi"}
START = pose_to_matrix(1.4, 0.0, 1.2, 0.0, 90.0, 0.0)


async def _robot(port: int, stop: asyncio.Event) -> None:
    """Send a <Rob> every 4 ms (answers are read and dropped by the socket buffer)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.setblocking(False)
        ipoc = 1000
        while not stop.is_set():
            sock.sendto(rob_packet(ipoc, START), ("127.0.0.1", port))
            with contextlib.suppress(BlockingIOError):
                while sock.recv(65536):
                    pass
            ipoc += 4
            await asyncio.sleep(0.004)


@pytest.mark.asyncio(loop_scope="function")
async def test_a_viewer_gets_server_info_the_channels_and_a_subscribed_channel(
    tmp_path: Path,
) -> None:
    settings = Settings(
        rsi=RsiConfig(host="127.0.0.1", port=0),
        safety=SafetyConfig(stop_cycles=2),
        telemetry=TelemetryConfig(live=True, live_port=0),
    )
    csv = tmp_path / "run.csv"  # the per-cycle CSV still written alongside the live view
    service = make_service(settings, csv, with_vision=False)
    serving = await serve_in_background(service)
    stop = asyncio.Event()
    assert service.local_addr is not None and service.publisher is not None
    robot = asyncio.create_task(_robot(service.local_addr[1], stop))
    try:
        url = f"ws://127.0.0.1:{service.publisher.live_port}"
        offered = ["foxglove.websocket.v1", "foxglove.sdk.v1"]
        async with websockets.connect(url, subprotocols=offered) as ws:  # type: ignore[arg-type]
            assert ws.subprotocol == "foxglove.sdk.v1"
            ops: dict[str, dict] = {}
            channels: dict[str, dict] = {}
            async with asyncio.timeout(10):
                while "serverInfo" not in ops or set(channels) != TOPICS:
                    msg = json.loads(await ws.recv())
                    ops[msg["op"]] = msg
                    if msg["op"] == "advertise":
                        channels.update({c["topic"]: c for c in msg["channels"]})
            assert ops["serverInfo"]["name"] == "fvs-rsi"
            assert channels["/tf"]["schemaName"] == "foxglove.FrameTransforms"
            assert channels["/rsi"]["encoding"] == "json"
            sub = {"id": 7, "channelId": channels["/rsi"]["id"]}
            await ws.send(json.dumps({"op": "subscribe", "subscriptions": [sub]}))
            async with asyncio.timeout(10):
                while not isinstance(frame := await ws.recv(), bytes):
                    pass
            # Message data: opcode 1, subscription id (u32), log time (u64 ns), then the JSON.
            opcode, sub_id, log_time_ns = struct.unpack_from("<BIQ", frame)
            assert (opcode, sub_id) == (1, 7)
            body = json.loads(frame[13:])
            assert body["ipoc"] >= 1000 and body["packets"] >= 1
            assert abs(log_time_ns * 1e-9 - time.time()) < 5.0
        async with asyncio.timeout(10):
            while service.core.counters.cycles < 100:
                await asyncio.sleep(0.01)
    finally:
        stop.set()
        await robot
        service.stop()
        assert await serving == 0
    rows = csv.read_text().splitlines()
    assert rows[0].startswith("t_s,ipoc,") and len(rows) - 1 == service.core.counters.cycles >= 100


def test_a_live_port_in_use_is_refused_with_one_line_and_exit_2(tmp_path: Path) -> None:
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        toml = f'[rsi]\nhost = "127.0.0.1"\nport = 0\n[telemetry]\nlive_port = {port}\n'
        proc = run_serve(tmp_path, toml, "--no-vision", "--live")
    err = proc.stderr.strip()
    assert proc.returncode == 2, err
    assert err == (
        f"fvs-rsi serve: cannot serve the live view on 127.0.0.1:{port}: "
        "Failed to bind port: Address already in use (os error 98)"
    )
    assert '"serving"' not in proc.stdout
