"""Closed-loop timing of the service, against the floor of a bare uvloop UDP echo.

Per run (default 3 runs, medians printed at the end):
- floor: the bundled emulator (its own process) drives a bare uvloop DatagramProtocol in another
  process that answers each <Rob> with a fixed zero <Sen> carrying the IPOC (a regex, no XML
  parser): what loopback UDP, uvloop and the scheduler cost on this machine;
- the service at 30 fps and at 90 fps: `fvs-rsi demo`'s closed loop (emulator process, the
  service in this process on uvloop, the synthetic D435 in its worker process) on the paper's
  move.
Answer time as the emulator sees it (its send -> the matching answer), p50/p99/p99.9/max, and
late cycles. By default all of it runs at SCHED_FIFO where permitted (echo and service 10, the
emulator 20), as a cell would run it; --realtime-priority 0 measures the default scheduler.
Targets: 0 late cycles in 15,000; service p99 <= 3x the echo's p99; max < 2 ms.

    python benchmarks/bench_service.py [--seconds 60] [--runs 3] [--realtime-priority 10]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import multiprocessing as mp
import re
import statistics
import subprocess
import sys
import tempfile
from multiprocessing.connection import Connection
from pathlib import Path

import uvloop

from fvs_rsi.logs import configure_logging
from fvs_rsi.realtime import realtime_priority
from fvs_rsi.service.bundled import demo_settings, emulator_command, run_demo

_IPOC = re.compile(rb"<IPOC>(\d+)</IPOC>")
_ANSWER = (
    b'<Sen Type="ImFree"><RKorr X="0.0000" Y="0.0000" Z="0.0000" A="0.0000" B="0.0000" '
    b'C="0.0000"/><IPOC>%s</IPOC></Sen>'
)


class _Echo(asyncio.DatagramProtocol):
    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = transport

    def datagram_received(self, data: bytes, addr: tuple[str, int]) -> None:
        m = _IPOC.search(data)
        if m is not None:
            self.transport.sendto(_ANSWER % m.group(1), addr)  # type: ignore[attr-defined]


def _echo_server(conn: Connection, priority: int) -> None:
    async def serve() -> None:
        loop = asyncio.get_running_loop()
        transport, _ = await loop.create_datagram_endpoint(_Echo, local_addr=("127.0.0.1", 0))
        conn.send(transport.get_extra_info("sockname")[1])
        await asyncio.Event().wait()

    with realtime_priority(priority):
        uvloop.run(serve())


def floor_run(seconds: float, out: Path, priority: int) -> dict:
    """The emulator against the bare echo, both at the priorities the service run gets."""
    ctx = mp.get_context("spawn")
    parent, child = ctx.Pipe()
    proc = ctx.Process(target=_echo_server, args=(child, priority), daemon=True)
    proc.start()
    try:
        port = parent.recv()
        extra = ("--realtime-priority", str(priority + 10)) if priority > 0 else ()
        cmd = emulator_command(port, seconds, out, 0.004, "base", extra_args=extra)
        subprocess.run(cmd, check=False, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    finally:
        proc.terminate()
        proc.join()
    return json.loads((out / "emulator_summary.json").read_text())


def service_run(seconds: float, fps: int, out: Path, priority: int) -> dict:
    settings = demo_settings(fps=fps, realtime_priority=priority)
    demo = uvloop.run(run_demo(settings, seconds, out))
    emu = dict(demo.emulator_summary)
    emu["service_answer_us"] = demo.service.totals()["answer_us"]
    return emu


def _row(name: str, emu: dict) -> str:
    r = emu["rtt_us"]
    return (
        f"{name:<12} cycles {emu['cycles']:>6}  late {emu['late']:>4}  rtt_us p50 {r['p50']:>7.1f}"
        f"  p99 {r['p99']:>7.1f}  p99.9 {r['p999']:>7.1f}  max {r['max']:>8.1f}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument(
        "--realtime-priority",
        type=int,
        default=10,
        help="SCHED_FIFO for echo/service (emulator +10) where permitted; 0 = off",
    )
    args = parser.parse_args()
    configure_logging("json", "warning")
    results: dict[str, list[dict]] = {"echo": [], "service 30fps": [], "service 90fps": []}
    with tempfile.TemporaryDirectory() as tmp:
        for run in range(args.runs):
            for name in results:
                out = Path(tmp) / f"{run}-{name.replace(' ', '-')}"
                out.mkdir()
                if name == "echo":
                    emu = floor_run(args.seconds, out, args.realtime_priority)
                else:
                    fps = int(name.split()[1][:2])
                    emu = service_run(args.seconds, fps, out, args.realtime_priority)
                results[name].append(emu)
                print(f"run {run + 1}: {_row(name, emu)}", flush=True)
    print("\nmedians of", args.runs, "runs:")
    for name, runs in results.items():
        med = {
            "cycles": int(statistics.median(r["cycles"] for r in runs)),
            "late": statistics.median(r["late"] for r in runs),
            "rtt_us": {
                k: statistics.median(r["rtt_us"][k] for r in runs)
                for k in ("p50", "p99", "p999", "max")
            },
        }
        print(_row(name, med))
    echo_p99 = statistics.median(r["rtt_us"]["p99"] for r in results["echo"])
    for name in ("service 30fps", "service 90fps"):
        p99 = statistics.median(r["rtt_us"]["p99"] for r in results[name])
        print(f"{name}: p99 / echo p99 = {p99 / echo_p99:.2f}")


if __name__ == "__main__":
    sys.exit(main())
