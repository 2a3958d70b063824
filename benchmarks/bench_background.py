"""The camera worker's CPU priority against a host load: its frame rate and the service's answers.

For each placement of the worker (``[vision] worker_policy:worker_nice:worker_session``; the
worker always on the core(s) the service does not use, realtime.background_cpus) and each host
load (N busy loops at nice 0 in other processes, each in a session of its own as another
program on the cell PC would be: a browser, a viewer, a compile), one closed loop of the
service with the synthetic camera against the bundled emulator: the observations the worker
made per second (from its first one: its start-up is not counted), and the answer round trip
p50/p99, the late count and the longest run of late answers as the emulator measured them. The
service runs at the default scheduler or, with ``--service-fifo P``, at SCHED_FIFO P (root or
CAP_SYS_NICE). The emulator stands in for the robot, a machine of its own, so it runs at
SCHED_FIFO 20 where permitted in every case (the load must not stall the robot's own clock).
Placements, loads and runs alternate, so that a neighbour's load on this shared machine falls
on all of them alike; medians over the runs.

    python benchmarks/bench_background.py [--seconds 8] [--runs 3] [--loads 0,2,4]
        [--placements idle:19:service,other:10,...] [--fps 90] [--service-fifo 0]
    python benchmarks/bench_background.py --shares   # the share of a core per nice and session
"""

from __future__ import annotations

import argparse
import asyncio
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Awaitable, Callable
from pathlib import Path

import numpy as np
import uvloop
from bench_service import _read_summary, client_command

from fvs_rsi.config import Settings
from fvs_rsi.logs import configure_logging
from fvs_rsi.pose import pose_to_matrix
from fvs_rsi.service.app import make_service, serve_in_background
from fvs_rsi.service.bundled import demo_settings
from fvs_rsi.service.runner import Service
from fvs_rsi.vision.worker import VisionWorker
from sim import paper_scenario

PLACEMENTS = (
    "idle:19:service",  # the placement before [vision] worker_session
    "batch:19:service",
    "other:19:service",
    "other:10:service",
    "other:0:service",
    "idle:19",
    "other:19",
    "other:10",  # the default
    "other:0",
)
_ROBOT_FIFO = 20
# Each load and share process first asks to die with this benchmark (child_lifetime): a busy
# loop left behind by a killed benchmark would take a core until someone found it.
_WITH_BENCH = (
    f"from fvs_rsi.child_lifetime import die_with_parent; die_with_parent({os.getpid()})\n"
)
_BUSY = _WITH_BENCH + "while True: pass"


def start_load(n: int) -> list[subprocess.Popen]:
    """N busy loops at nice 0, each its own session (so its own autogroup where the kernel
    groups by session, as separate programs are)."""
    return [
        subprocess.Popen([sys.executable, "-c", _BUSY], start_new_session=True) for _ in range(n)
    ]


def stop_load(load: list[subprocess.Popen]) -> None:
    for proc in load:
        proc.kill()
    for proc in load:
        proc.wait()


_PINNED = "import os, sys; os.sched_setaffinity(0, [1]); os.nice(int(sys.argv[1])); exec({!r})"
_SERVICE_LIKE = (  # 0.6 ms of work every 4 ms on core 0, like the service at the default scheduler
    _WITH_BENCH
    + "import os, time\nos.sched_setaffinity(0, [0])\nwhile True:\n t = time.perf_counter()\n"
    " while time.perf_counter() - t < 0.0006: pass\n time.sleep(0.0034)"
)


def cpu_ticks(proc: subprocess.Popen) -> int:
    fields = Path(f"/proc/{proc.pid}/stat").read_text().rsplit(")", 1)[1].split()
    return int(fields[11]) + int(fields[12])  # utime + stime


def share(nice: int, own_session: bool, seconds: float = 4.0) -> float:
    """The share of core 1 a busy worker-like loop at ``nice`` gets against one busy nice-0 loop
    of another session, beside a service-like process of the bench's session on core 0; the
    worker-like loop in the bench's session or in one of its own."""
    worker = subprocess.Popen(
        [sys.executable, "-c", _PINNED.format(_BUSY), str(nice)], start_new_session=own_session
    )
    others = [
        subprocess.Popen(
            [sys.executable, "-c", _PINNED.format(_BUSY), "0"], start_new_session=True
        ),
        subprocess.Popen([sys.executable, "-c", _SERVICE_LIKE]),
    ]
    time.sleep(seconds)
    mine, theirs = cpu_ticks(worker), cpu_ticks(others[0])
    stop_load([worker, *others])
    return mine / max(1, mine + theirs)


def print_shares() -> None:
    for own in (False, True):
        for nice in (19, 10, 0):
            where = "own session" if own else "bench's session"
            print(f"nice {nice:2d} {where:<15} {share(nice, own):6.1%} of core 1")


def placed(settings: Settings, placement: str) -> Settings:
    """``settings`` with the worker at ``policy:nice[:session]`` ([vision] worker_policy,
    worker_nice, worker_session; the session "own" unless given)."""
    policy, nice, *session = placement.split(":")
    vision = settings.vision.model_dump()
    vision.update(
        worker_policy=policy, worker_nice=int(nice), worker_session=session[0] if session else "own"
    )
    return Settings.model_validate({**settings.model_dump(), "vision": vision})


async def first_observation(
    vision: VisionWorker, t_base_tcp: np.ndarray, within_s: float = 60.0
) -> tuple[int, float] | None:
    """Show the worker the robot's start pose until its first observation (the worker's
    start-up, a fresh interpreter, is not counted in its rate): that one's number and when it
    was seen (every 10 ms); None if none came ``within_s`` (a starved or dead worker)."""
    end = time.monotonic() + within_s
    while (obs := vision.peek()) is None:
        if time.monotonic() > end:
            return None
        vision.publish_tcp_pose(time.monotonic(), t_base_tcp)
        await asyncio.sleep(0.01)
    return obs.seq, time.monotonic()


Hook = Callable[[Service, tuple[float, ...]], Awaitable[None]]


async def emulator_loop(
    service: Service, seconds: float, out: Path, robot_prio: int, before: Hook, after: Hook
) -> None:
    """Serve ``service`` to the bundled emulator for ``seconds`` (at SCHED_FIFO ``robot_prio``
    where permitted; its summary in ``out``), then stop it. ``before(service, start_mm_deg)``
    runs once it serves, before the emulator starts; ``after`` once the emulator has ended,
    before the service stops."""
    task = await serve_in_background(service)
    try:
        assert service.local_addr is not None
        settings = service.settings
        true_mount = (settings.vision.synthetic.mount or settings.camera.mount).matrix()
        start_mm_deg = paper_scenario.flange_start_mm_deg(true_mount)
        await before(service, start_mm_deg)
        start = ",".join(f"{v:g}" for v in start_mm_deg)
        cmd = client_command("emulator", service.local_addr[1], seconds, out, start, robot_prio)
        with (out / "client.log").open("wb") as log:
            proc = await asyncio.create_subprocess_exec(*cmd, stdout=log, stderr=log)
            await proc.wait()
        await after(service, start_mm_deg)
    finally:
        service.stop()
        await task


async def closed_loop(settings: Settings, seconds: float, out: Path) -> dict:
    """One loop: the emulator's summary, and the observations the worker made per second
    while it ran."""
    seen: list[tuple[int, float] | None] = []

    async def warm_up(service: Service, start_mm_deg: tuple[float, ...]) -> None:
        assert service.vision is not None
        x, y, z, a, b, c = start_mm_deg
        t_base_tcp = pose_to_matrix(x * 1e-3, y * 1e-3, z * 1e-3, a, b, c)
        seen.append(await first_observation(service.vision, t_base_tcp))

    async def count(service: Service, _: tuple[float, ...]) -> None:
        last = service.vision.peek() if service.vision is not None else None
        seen.append((last.seq, time.monotonic()) if last is not None else None)

    service = make_service(settings, None, with_vision=True)
    await emulator_loop(service, seconds, out, _ROBOT_FIFO, warm_up, count)
    first, last = seen
    summary = _read_summary(out)
    summary["vision_fps"] = 0.0
    if first is not None and last is not None:
        summary["vision_fps"] = (last[0] - first[0]) / (last[1] - first[1])
    return summary


def _cell(runs: list[dict]) -> str:
    ok = [r for r in runs if (r.get("rtt_us") or {}).get("p99") is not None]
    if not ok:
        return "no answers"

    def med(key: str) -> float:
        return statistics.median(r["rtt_us"][key] if key in r["rtt_us"] else r[key] for r in ok)

    return (
        f"{statistics.median(r['vision_fps'] for r in ok):5.1f} fps  p50 {med('p50'):6.0f}"
        f"  p99 {med('p99'):6.0f} us  late {statistics.median(r['late'] for r in ok):4g}"
        f"  run {statistics.median(r.get('max_consecutive_late', 0) for r in ok):3g}"
    )


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=8.0, help="one closed loop, s")
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--loads", default="0,2,4", help="busy loops at nice 0, comma-separated")
    parser.add_argument("--placements", default=",".join(PLACEMENTS), help="policy:nice,...")
    parser.add_argument("--fps", type=int, default=90, choices=(30, 60, 90))
    parser.add_argument("--service-fifo", type=int, default=0, help="SCHED_FIFO; 0 = off")
    parser.add_argument(
        "--shares",
        action="store_true",
        help="only the CPU share of a busy loop per nice and session (needs 2 cores)",
    )
    args = parser.parse_args()
    if args.shares:
        print_shares()
        return 0
    loads = [int(n) for n in args.loads.split(",") if n]
    placements = [p for p in args.placements.split(",") if p]
    base = demo_settings(fps=args.fps, realtime_priority=args.service_fifo)
    try:
        settings = {p: placed(base, p) for p in placements}
    except ValueError as exc:  # a policy or nice level [vision] refuses
        parser.error(f"--placements: {exc}")
    configure_logging("json", "warning")
    results: dict[tuple[int, str], list[dict]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for run in range(args.runs):
            for n in loads:
                load = start_load(n)
                try:
                    for p in placements:
                        out = Path(tmp) / f"{run}-{n}-{p.replace(':', '_')}"
                        out.mkdir()
                        got = uvloop.run(closed_loop(settings[p], args.seconds, out))
                        results.setdefault((n, p), []).append(got)
                        print(f"run {run + 1} load {n} {p:<9} {_cell([got])}", flush=True)
                finally:
                    stop_load(load)
    fifo = f"SCHED_FIFO {args.service_fifo}" if args.service_fifo else "the default scheduler"
    print(
        f"\nmedians of {args.runs} run(s), {args.seconds:g} s each, {args.fps} fps camera, "
        f"service at {fifo}:"
    )
    for n in loads:
        for p in placements:
            print(f"  load {n}  {p:<9} {_cell(results[(n, p)])}")
    print(f"(load average at the end: {os.getloadavg()[0]:.2f})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
