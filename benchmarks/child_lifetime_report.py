"""What a killed fvs-rsi leaves behind: how long its children outlive it (docs/service.md).

Each program runs in a session of its own; after ``--wait`` seconds the processes it started
are read from /proc's parent links, it gets the signal (SIGKILL: no handler, no atexit, as
``docker kill`` or the OOM killer end it; SIGTERM at the benchmark's own handling), and
/proc is polled until every one of them is gone or ``--cap`` seconds have passed; what still
runs then is named, and killed.

    python benchmarks/child_lifetime_report.py [--cap 10]

Scenarios: ``serve`` with the synthetic camera (SIGKILL 15 s in), the offline ``scan``
(SIGKILL 12 s in), the ``demo`` (SIGKILL 20 s in: its emulator ends on its RSI timeout, as a
robot does), ``bench_service.py`` in its echo loop (SIGTERM and SIGKILL 6 s in).
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

_HERE = Path(__file__).resolve().parent


def _parents() -> dict[int, tuple[int, bool]]:
    """pid -> (parent pid, running: not a zombie), from /proc."""
    table = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            text = (entry / "stat").read_text()
        except OSError:
            continue
        state, ppid = text[text.rindex(")") + 2 :].split()[:2]
        table[int(entry.name)] = (int(ppid), state != "Z")
    return table


def _descendants(pid: int) -> set[int]:
    table = _parents()
    found: set[int] = set()
    frontier = {pid}
    while frontier:
        frontier = {p for p, (ppid, alive) in table.items() if ppid in frontier and alive} - found
        found |= frontier
    return found


def _running(pids: set[int]) -> set[int]:
    table = _parents()
    return {p for p in pids if p in table and table[p][1]}


def _name(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()[:70]
    except OSError:
        return "?"


def measure(cmd: list[str], sig: signal.Signals, wait_s: float, cap_s: float, cwd: Path) -> str:
    with tempfile.TemporaryFile() as log:
        proc = subprocess.Popen(cmd, stdout=log, stderr=log, start_new_session=True, cwd=cwd)
        time.sleep(wait_s)
        children = _descendants(proc.pid)
        names = {pid: _name(pid) for pid in children}
        t0 = time.monotonic()
        proc.send_signal(sig)
        proc.wait()
        left = _running(children)
        while left and time.monotonic() - t0 < cap_s:
            time.sleep(0.01)
            left = _running(left)
        gone_s = time.monotonic() - t0
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    if not left:
        return f"{len(children)} children, all gone {gone_s:.2f} s after the signal"
    survivors = "; ".join(names[pid] for pid in sorted(left))
    return f"{len(children)} children, {len(left)} still running after {cap_s:g} s: {survivors}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cap", type=float, default=10.0, help="how long to wait for them, s")
    args = parser.parse_args()
    if args.cap <= 0:
        parser.error("--cap > 0")
    if not Path("/proc/self/stat").is_file():
        parser.error("reads /proc: Linux only")
    py = sys.executable
    with tempfile.TemporaryDirectory() as tmp:
        cfg = Path(tmp) / "cell.toml"
        cfg.write_text(
            '[rsi]\nhost = "127.0.0.1"\nport = 0\nallowed_robots = ["127.0.0.1"]\n'
            '[vision]\nsource = "synthetic"\n'
        )
        bench = [py, "bench_service.py", "--seconds", "5", "--runs", "1"]
        bench += ["--servers", "echo,30", "--clients", "emulator"]
        scenarios = [
            ("serve, synthetic camera", [py, "-m", "fvs_rsi", "serve", "--config", str(cfg)],
             signal.SIGKILL, 15.0),
            ("scan, offline", [py, "-m", "fvs_rsi", "scan", "--out", f"{tmp}/scan",
             "--no-plots", "--processes", "2"], signal.SIGKILL, 12.0),
            ("demo", [py, "-m", "fvs_rsi", "demo", "--out", f"{tmp}/demo", "--no-plots",
             "--duration", "30"], signal.SIGKILL, 20.0),
            ("bench_service, echo loop", bench, signal.SIGTERM, 6.0),
            ("bench_service, echo loop", bench, signal.SIGKILL, 6.0),
        ]  # fmt: skip
        for label, cmd, sig, wait_s in scenarios:
            got = measure(cmd, sig, wait_s, args.cap, _HERE)
            print(f"{label:<26} {sig.name} {wait_s:g} s in: {got}", flush=True)
    print(f"(load average: {os.getloadavg()[0]:.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
