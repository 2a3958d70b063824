"""Closed-loop timing of the service as the robot sees it, next to a bare echo and RSIPI.

Servers, one after the other in every run (the same machine state for all of them):
- echo: a bare uvloop DatagramProtocol in its own process answering each <Rob> with a fixed
  zero <Sen> carrying the IPOC (a regex, no XML parser): what loopback UDP, uvloop and the
  scheduler cost here, the floor;
- rsipi: RSIPI's ``RSIClient`` (PyPI ``rsipi``; its sensor side answering from its own network
  process with zero corrections, no control), installed into a scratch folder by this
  benchmark, not a dependency of the project; skipped with one line where it cannot be
  installed; at the default scheduler (it asks for no realtime priority itself);
- service: fvs-rsi's Service in this process on uvloop: without vision, and with the synthetic
  D435 (its worker process) at 30 and at 90 fps on the paper's move, with ``[rsi] keep_warm =
  "off"``; ``nonewarm``, ``30warm``, ``90warm``: the same with it ``"on"`` at ``--keep-warm
  LEAD_US,CAP_US`` (500,1500: the defaults), beside the same service off (none, 30, 90) in the
  run. (Neither is the default "auto", so a label says what ran: at SCHED_FIFO with 2 CPUs,
  "auto" is the warm server.)

Clients, each against every server:
- emulator: the bundled KR 120 emulator (sim, its own process);
- independent: benchmarks/independent_robot.py, a minimal robot that shares no code with the
  project (so a bug in the shared protocol or timing code cannot hide in both).

Per server and client: late answers (not there by the robot's next send), the longest run of
consecutive late ones, the answer round trip p50/p99/p99.9/max, and the ratio to the echo's
p99, the difference to its p50 and the ratio to RSIPI's p99, measured by the same client in the
same run; then the medians over the runs. ``--host-probe``: also how often and how long the VM
itself stopped during each loop (host_freeze.py), the echo's share of late answers included.
By default the servers run at SCHED_FIFO 10 and the clients at 20 where permitted (root), as a
cell would run it; --realtime-priority 0 measures the default scheduler.

    python benchmarks/bench_service.py [--seconds 60] [--runs 3] [--realtime-priority 10]
        [--servers echo,rsipi,none,30,90] [--clients emulator,independent] [--host-probe]
        [--keep-warm 500,1500] (the servers nonewarm, 30warm, 90warm)

The full default is 3 × 10 one-minute loops (about 35 min); ``--seconds 20 --runs 3`` about
12 min; ``--seconds 5 --runs 1`` about 2 minutes.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import multiprocessing as mp
import os
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from multiprocessing.connection import Connection
from pathlib import Path

import uvloop
from host_freeze import HostFreezeProbe
from host_freeze import summary as freeze_summary

from fvs_rsi.child_lifetime import die_with_parent, exit_on_sigterm
from fvs_rsi.logs import configure_logging
from fvs_rsi.realtime import realtime_priority
from fvs_rsi.service.app import make_service, serve_in_background
from fvs_rsi.service.bundled import demo_settings, emulator_command
from fvs_rsi.service.runner import Service
from sim import paper_scenario

_HERE = Path(__file__).resolve().parent
_IPOC = re.compile(rb"<IPOC>(\d+)</IPOC>")
_ANSWER = (
    b'<Sen Type="ImFree"><RKorr X="0.0000" Y="0.0000" Z="0.0000" A="0.0000" B="0.0000" '
    b'C="0.0000"/><IPOC>%s</IPOC></Sen>'
)
SERVERS = ("echo", "rsipi", "none", "30", "90")  # none/30/90: the service, vision off / fps
WARM_SERVERS = ("nonewarm", "30warm", "90warm")  # the same with keep-warm on
CLIENTS = ("emulator", "independent")
_CYCLE_S = 0.004

# RSIPI's RSIClient bound to 127.0.0.1:PORT (its RSI_EthernetConfig.xml), answering until
# SECONDS are over. At the scheduler it runs itself with (it asks for no realtime priority; run
# at SCHED_FIFO here, its processes took the machine: the benchmark itself stopped running).
_RSIPI_MAIN = """
import logging, sys, time
sys.path.insert(0, sys.argv[1])
logging.disable(logging.CRITICAL)
from RSIPI.rsi_client import RSIClient
client = RSIClient(sys.argv[2])
client.start()
time.sleep(float(sys.argv[3]))
client.stop()
"""
_RSIPI_CONFIG = """<ROOT>
  <CONFIG><IP_NUMBER>127.0.0.1</IP_NUMBER><PORT>{port}</PORT><SENTYPE>ImFree</SENTYPE>
  <ONLYSEND>FALSE</ONLYSEND></CONFIG>
  <SEND><ELEMENTS>
    <ELEMENT TAG="DEF_RIst" TYPE="DOUBLE" INDX="INTERNAL" />
    <ELEMENT TAG="DEF_RSol" TYPE="DOUBLE" INDX="INTERNAL" />
    <ELEMENT TAG="DEF_Delay" TYPE="LONG" INDX="INTERNAL" />
  </ELEMENTS></SEND>
  <RECEIVE><ELEMENTS>
    <ELEMENT TAG="DEF_EStr" TYPE="STRING" INDX="INTERNAL" />
    <ELEMENT TAG="RKorr.X" TYPE="DOUBLE" INDX="1" HOLDON="0" />
    <ELEMENT TAG="RKorr.Y" TYPE="DOUBLE" INDX="2" HOLDON="0" />
    <ELEMENT TAG="RKorr.Z" TYPE="DOUBLE" INDX="3" HOLDON="0" />
    <ELEMENT TAG="RKorr.A" TYPE="DOUBLE" INDX="4" HOLDON="0" />
    <ELEMENT TAG="RKorr.B" TYPE="DOUBLE" INDX="5" HOLDON="0" />
    <ELEMENT TAG="RKorr.C" TYPE="DOUBLE" INDX="6" HOLDON="0" />
  </ELEMENTS></RECEIVE>
</ROOT>
"""


class _Echo(asyncio.DatagramProtocol):
    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = transport

    def datagram_received(self, data: bytes, addr: tuple[str, int]) -> None:
        m = _IPOC.search(data)
        if m is not None:
            self.transport.sendto(_ANSWER % m.group(1), addr)  # type: ignore[attr-defined]


def _echo_server(conn: Connection, priority: int) -> None:
    die_with_parent()  # it serves until terminated: it must not outlive a killed benchmark

    async def serve() -> None:
        loop = asyncio.get_running_loop()
        transport, _ = await loop.create_datagram_endpoint(_Echo, local_addr=("127.0.0.1", 0))
        conn.send(transport.get_extra_info("sockname")[1])
        await asyncio.Event().wait()

    with realtime_priority(priority):
        uvloop.run(serve())


def _free_udp_port() -> int:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def install_rsipi(scratch: Path) -> str | None:
    """``pip install --target scratch rsipi``; None when it worked, else why not (one line)."""
    if (scratch / "RSIPI" / "rsi_client.py").is_file():
        return None
    cmd = [sys.executable, "-m", "pip", "install", "--quiet", "--target", str(scratch), "rsipi"]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    except (OSError, subprocess.TimeoutExpired) as exc:
        return f"pip install rsipi failed: {exc}"
    if done.returncode != 0 or not (scratch / "RSIPI" / "rsi_client.py").is_file():
        last = (done.stderr.strip().splitlines() or ["no output"])[-1]
        return f"pip install rsipi failed: {last[:160]}"
    return None


def client_command(client: str, port: int, seconds: float, out: Path, start: str, prio: int):
    """The robot side: the bundled emulator or the independent client, its summary in out/."""
    extra = ("--realtime-priority", str(prio)) if prio > 0 else ()
    if client == "emulator":
        start_mm_deg = [float(v) for v in start.split(",")]
        return emulator_command(port, seconds, out, _CYCLE_S, "base", start_mm_deg, extra)
    return [
        sys.executable,
        str(_HERE / "independent_robot.py"),
        "--port",
        str(port),
        "--seconds",
        f"{seconds:g}",
        f"--start={start}",
        "--out",
        str(out / "emulator_summary.json"),
        *extra,
    ]


def _read_summary(out: Path) -> dict:
    path = out / "emulator_summary.json"
    return json.loads(path.read_text()) if path.is_file() else {}


def _probe(seconds: float, on: bool) -> HostFreezeProbe | None:
    """The host-freeze probe over the client's run (--host-probe), else None."""
    return HostFreezeProbe(seconds) if on else None


def _with_freezes(summary: dict, probe: HostFreezeProbe | None) -> dict:
    if probe is not None:
        summary["host_freezes"] = freeze_summary(probe.result())
    return summary


def run_client_blocking(cmd: list[str], out: Path, watch: HostFreezeProbe | None) -> dict:
    with (out / "client.log").open("wb") as log:
        subprocess.run(cmd, check=False, stdout=log, stderr=log)
    return _with_freezes(_read_summary(out), watch)


def echo_run(client: str, seconds: float, out: Path, priority: int, probe: bool) -> dict:
    ctx = mp.get_context("spawn")
    parent, child = ctx.Pipe()
    proc = ctx.Process(target=_echo_server, args=(child, priority), daemon=True)
    proc.start()
    try:
        port = parent.recv()
        start = ",".join(f"{v:g}" for v in paper_scenario.FLANGE_START_MM_DEG)
        cmd = client_command(client, port, seconds, out, start, priority + 10 if priority else 0)
        return run_client_blocking(cmd, out, _probe(seconds, probe))
    finally:
        proc.terminate()
        proc.join()


def rsipi_run(
    client: str, seconds: float, out: Path, priority: int, scratch: Path, probe: bool
) -> dict:
    port = _free_udp_port()
    cfg = out / "RSI_EthernetConfig.xml"
    cfg.write_text(_RSIPI_CONFIG.format(port=port))
    log = (out / "rsipi.log").open("wb")
    server = subprocess.Popen(
        [
            sys.executable,
            "-c",
            _RSIPI_MAIN,
            str(scratch),
            str(cfg),
            f"{seconds + 5:g}",
        ],
        stdout=log,
        stderr=log,
        start_new_session=True,  # its network process too is ended with the group below
    )
    try:
        # It binds in its network process after the start signal, and says nothing on stdout
        # when it has (a line printed after start() never came through a pipe here).
        _wait_until_bound(port, 10.0)
        start = ",".join(f"{v:g}" for v in paper_scenario.FLANGE_START_MM_DEG)
        cmd = client_command(client, port, seconds, out, start, priority + 10 if priority else 0)
        return run_client_blocking(cmd, out, _probe(seconds, probe))
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(server.pid, signal.SIGTERM)
        try:
            server.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(server.pid, signal.SIGKILL)
            server.wait()
        log.close()


def _wait_until_bound(port: int, timeout_s: float) -> None:
    """Until a UDP socket is bound to ``port`` (read from /proc/net/udp, so the check never
    takes the port itself), at most ``timeout_s``; 3 s where there is no /proc."""
    table = Path("/proc/net/udp")
    if not table.is_file():
        time.sleep(3.0)
        return
    wanted = f":{port:04X}"
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        lines = table.read_text().splitlines()[1:]
        if any(line.split()[1].endswith(wanted) for line in lines if len(line.split()) > 1):
            return
        time.sleep(0.05)


async def _service_session(
    client: str,
    fps: int | None,
    seconds: float,
    out: Path,
    prio: int,
    probe: bool,
    keep_warm_us: tuple[int, int] | None,
):
    settings = demo_settings(fps=fps, realtime_priority=prio)
    # On at the given lead and cap, or off: never the default's "auto", so a server's label
    # says what ran.
    warm: dict[str, object] = {"keep_warm": "off"}
    if keep_warm_us is not None:
        lead_us, cap_us = keep_warm_us
        warm = {"keep_warm": "on", "keep_warm_lead_us": lead_us, "keep_warm_spin_cap_us": cap_us}
    rsi = settings.rsi.model_copy(update=warm)
    settings = settings.model_copy(update={"rsi": rsi})
    service = make_service(settings, None, with_vision=fps is not None)
    task = await serve_in_background(service)
    signalled = _end_on_signal(service)
    try:
        assert service.local_addr is not None
        true_mount = (settings.vision.synthetic.mount or settings.camera.mount).matrix()
        start = ",".join(f"{v:g}" for v in paper_scenario.flange_start_mm_deg(true_mount))
        cmd = client_command(
            client, service.local_addr[1], seconds, out, start, prio + 10 if prio else 0
        )
        watch = _probe(seconds, probe)
        # The loop's thread CPU (the service's answers, keep-warm's rehearsal and spin; the
        # vision worker is its own process) over the client's run.
        cpu0_s, wall0_s = time.thread_time(), time.monotonic()
        with (out / "client.log").open("wb") as log:
            proc = await asyncio.create_subprocess_exec(*cmd, stdout=log, stderr=log)
            try:  # until the client ends, or the service does (a signal)
                client = asyncio.ensure_future(proc.wait())
                await asyncio.wait({client, task}, return_when=asyncio.FIRST_COMPLETED)
            finally:
                if proc.returncode is None:
                    proc.kill()
                    await proc.wait()
        cpu_share = (time.thread_time() - cpu0_s) / (time.monotonic() - wall0_s)
    finally:
        service.stop()
        await task
    if signalled:
        raise SystemExit(128 + signalled[0])
    summary = _with_freezes(_read_summary(out), watch)
    totals = service.totals()
    summary["service_answer_us"] = totals["answer_us"]
    summary["keep_warm"] = totals["keep_warm"]
    summary["cpu_share"] = cpu_share
    return summary


def _end_on_signal(service: Service) -> list[int]:
    """SIGINT/SIGTERM during a service's session: that service stops as serve's own handler
    stops it (the robot braked, then let go), and then the benchmark ends (the returned list
    gets the signal) instead of going on to its next loop. In place of the service's handlers;
    it removes them at its end."""
    loop = asyncio.get_running_loop()
    signalled: list[int] = []

    def end(sig: int) -> None:
        signalled.append(sig)
        service.stop()

    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, end, sig)
    return signalled


def service_run(
    client: str,
    server: str,
    seconds: float,
    out: Path,
    priority: int,
    probe: bool,
    keep_warm_us: tuple[int, int],
) -> dict:
    warm = server.endswith("warm")
    base = server.removesuffix("warm")
    fps = None if base == "none" else int(base)
    session = _service_session(
        client, fps, seconds, out, priority, probe, keep_warm_us if warm else None
    )
    return uvloop.run(session)


def _label(server: str) -> str:
    base = server.removesuffix("warm")
    name = {"none": "serve no vision", "30": "serve 30 fps", "90": "serve 90 fps"}.get(base, base)
    return name + " warm" if server.endswith("warm") else name


def _row(name: str, emu: dict, refs: dict[str, dict]) -> str:
    """One server's figures; beside the echo's and RSIPI's of the same client (``refs``)."""
    r = emu.get("rtt_us") or {}
    if not r or r.get("p99") is None:
        return f"{name:<20} no answers (see client.log)"
    text = (
        f"{name:<20} cycles {emu['cycles']:>6}  late {emu['late']:>5}"
        f"  run {emu.get('max_consecutive_late', '-'):>3}  p50 {r['p50']:>7.1f}"
        f"  p99 {r['p99']:>7.1f}  p99.9 {r['p999']:>7.1f}  max {r['max']:>8.1f} us"
    )
    echo = (refs.get("echo") or {}).get("rtt_us") or {}
    if name != "echo" and echo.get("p99"):
        text += f"  p99/echo {r['p99'] / echo['p99']:.2f}"
        text += f"  p50-echo {r['p50'] - echo['p50']:+.0f} us"
    rsipi = (refs.get("rsipi") or {}).get("rtt_us") or {}
    if name not in ("echo", "rsipi") and rsipi.get("p99"):
        text += f"  p99/rsipi {r['p99'] / rsipi['p99']:.2f}"
    if emu.get("cpu_share") is not None:
        text += f"  cpu {emu['cpu_share']:.0%}"
    if emu.get("keep_warm"):  # answers whose packet came while the rehearsal ran
        text += f"  overlapped {emu['keep_warm']['overlapped']}"
    if "host_freezes" in emu:
        f = emu["host_freezes"]
        text += f"  host freezes {f['count']} (longest {f['longest_ms']:.1f} ms)"
    return text


def _median(runs: list[dict]) -> dict:
    ok = [r for r in runs if (r.get("rtt_us") or {}).get("p99") is not None]
    if not ok:
        return {}
    med = {
        "cycles": int(statistics.median(r["cycles"] for r in ok)),
        "late": statistics.median(r["late"] for r in ok),
        "max_consecutive_late": statistics.median(r.get("max_consecutive_late", 0) for r in ok),
        "rtt_us": {
            k: statistics.median(r["rtt_us"][k] for r in ok) for k in ("p50", "p99", "p999", "max")
        },
    }
    if all("cpu_share" in r for r in ok):
        med["cpu_share"] = statistics.median(r["cpu_share"] for r in ok)
    if all("host_freezes" in r for r in ok):
        med["host_freezes"] = {
            k: statistics.median(r["host_freezes"][k] for r in ok)
            for k in ("count", "longest_ms", "total_ms")
        }
    return med


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=60.0, help="one closed loop, s")
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument(
        "--realtime-priority",
        type=int,
        default=10,
        help="SCHED_FIFO for the servers (the clients +10) where permitted; 0 = off",
    )
    parser.add_argument(
        "--servers",
        default=",".join(SERVERS),
        help=f"of {','.join(SERVERS + WARM_SERVERS)}",
    )
    parser.add_argument(
        "--keep-warm",
        default="500,1500",
        metavar="LEAD_US,CAP_US",
        help="[rsi] keep_warm_lead_us, keep_warm_spin_cap_us of the *warm servers",
    )
    parser.add_argument("--clients", default=",".join(CLIENTS), help=f"of {','.join(CLIENTS)}")
    parser.add_argument("--scratch", type=Path, help="where rsipi is installed (default: a temp)")
    parser.add_argument(
        "--host-probe",
        action="store_true",
        help="also count the VM's own freezes in each run (host_freeze.py: FIFO 60, per CPU)",
    )
    args = parser.parse_args()
    servers = [s for s in args.servers.split(",") if s]
    clients = [c for c in args.clients.split(",") if c]
    bad = [s for s in servers if s not in SERVERS + WARM_SERVERS]
    bad += [c for c in clients if c not in CLIENTS]
    if bad or args.seconds <= 0 or args.runs < 1:
        parser.error(f"unknown server/client {bad}" if bad else "--seconds > 0, --runs >= 1")
    try:
        lead_us, cap_us = (int(v) for v in args.keep_warm.split(","))
    except ValueError:
        parser.error("--keep-warm takes LEAD_US,CAP_US, two integers")
    configure_logging("json", "warning")
    with tempfile.TemporaryDirectory() as tmp:
        scratch = args.scratch or Path(tmp) / "rsipi"
        if "rsipi" in servers:
            why = install_rsipi(scratch)
            if why is not None:
                print(f"rsipi column skipped: {why}", flush=True)
                servers.remove("rsipi")
        results: dict[tuple[str, str], list[dict]] = {}
        prio, probe = args.realtime_priority, args.host_probe
        for run in range(args.runs):
            for client in clients:
                refs: dict[str, dict] = {}  # the echo's and RSIPI's figures of this run
                for server in servers:
                    # Again before each loop: a service's session owns SIGTERM (it stops that
                    # service, as serve does) and leaves it at the default action after.
                    exit_on_sigterm()
                    out = Path(tmp) / f"{run}-{client}-{server}"
                    out.mkdir()
                    if server == "echo":
                        emu = echo_run(client, args.seconds, out, prio, probe)
                    elif server == "rsipi":
                        emu = rsipi_run(client, args.seconds, out, prio, scratch, probe)
                    else:
                        emu = service_run(
                            client, server, args.seconds, out, prio, probe, (lead_us, cap_us)
                        )
                    if server in ("echo", "rsipi"):
                        refs[server] = emu
                    results.setdefault((client, server), []).append(emu)
                    print(
                        f"run {run + 1} {client:<11} {_row(_label(server), emu, refs)}",
                        flush=True,
                    )
    print(f"\nmedians of {args.runs} run(s), {args.seconds:g} s each (late/run: of the cycles):")
    for client in clients:
        print(f"measured by the {client}:")
        meds = {server: _median(results[(client, server)]) for server in servers}
        for server in servers:
            print("  " + _row(_label(server), meds[server], meds))
    print(f"(load average while measuring: {os.getloadavg()[0]:.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
