"""Send-clock benchmark of the bundled KR 120 emulator.

A minimal sensor in another process answers every <Rob> at once with a zero correction
(parse_rob + build_sen, blocking socket); the emulator runs in this process on uvloop for
--cycles cycles (default 15,000 = 60 s at 4 ms), --runs times (default 3). Printed per run and
as medians: send-clock jitter (actual send - absolute deadline) p50/p99/max, late cycles,
round-trip time p50/p99/max. The goal: jitter p99 <= 200 us and 0 late cycles. Late cycles
measure the sensor process's scheduling as much as the emulator: on a shared machine a sensor
that gets no CPU for 4 ms makes its cycle late.

    python benchmarks/bench_emulator.py [--cycles 15000] [--runs 3] [--realtime-priority 0]
        [--spin-us 1000]
"""

from __future__ import annotations

import argparse
import gc
import multiprocessing as mp
import os
import socket
import statistics
from multiprocessing.connection import Connection

import uvloop

from fvs_rsi.child_lifetime import die_with_parent, exit_on_sigterm
from fvs_rsi.protocol import (
    CartesianPose,
    ProtocolError,
    SensorAnswer,
    build_sen,
    parse_rob,
)
from sim.emulator import EmulatorConfig, run_emulator
from sim.rsi_robot import RsiSetup

_ZERO = CartesianPose(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def zero_sensor(conn: Connection, priority: int) -> None:
    """Answer each datagram at once with a zero RKorr; runs until terminated (or the benchmark
    dies: child_lifetime)."""
    die_with_parent()
    if priority > 0:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    # This process imported numpy & co. with the benchmark module: a full collection would cost
    # milliseconds, i.e. a late answer now and then. Frozen, the answers come from nothing else.
    gc.collect()
    gc.freeze()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    conn.send(sock.getsockname()[1])
    while True:
        data, addr = sock.recvfrom(65536)
        try:
            ipoc = parse_rob(data).ipoc
        except ProtocolError:
            continue
        sock.sendto(build_sen(SensorAnswer(ipoc, _ZERO), "ImFree"), addr)


def one_run(cycles: int, cycle_s: float, priority: int, spin_s: float) -> dict:
    ctx = mp.get_context("spawn")
    parent, child = ctx.Pipe()
    proc = ctx.Process(target=zero_sensor, args=(child, priority), daemon=True)
    proc.start()
    try:
        port = parent.recv()
        cfg = EmulatorConfig(
            rsi=RsiSetup(cycle_s=cycle_s),
            cycles=cycles,
            realtime_priority=priority,
            spin_s=spin_s,
            freeze_gc=True,
        )
        return uvloop.run(run_emulator(cfg, ("127.0.0.1", port))).to_dict()
    finally:
        proc.terminate()
        proc.join(5)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=15_000)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--cycle-ms", type=float, default=4.0, choices=(4.0, 12.0))
    ap.add_argument(
        "--realtime-priority",
        type=int,
        default=0,
        help="SCHED_FIFO priority for the emulator and the sensor process (root; 0 = off)",
    )
    ap.add_argument("--spin-us", type=float, default=1000.0, help="busy-wait before each send")
    args = ap.parse_args()
    exit_on_sigterm()
    rows = []
    for i in range(args.runs):
        s = one_run(args.cycles, args.cycle_ms / 1e3, args.realtime_priority, args.spin_us * 1e-6)
        j, r = s["send_jitter_us"], s["rtt_us"]
        rows.append((j["p50"], j["p99"], j["max"], s["late"], r["p50"], r["p99"], r["max"]))
        notes = "; ".join(s["setup"]["notes"])
        print(
            f"run {i + 1}: {s['cycles']} cycles, jitter p50 {j['p50']} p99 {j['p99']} max "
            f"{j['max']} us, late {s['late']}, rtt p50 {r['p50']} p99 {r['p99']} max "
            f"{r['max']} us {notes}",
            flush=True,
        )
    med = [statistics.median(col) for col in zip(*rows, strict=True)]
    print(
        f"median of {args.runs}: jitter p50 {med[0]:.1f} p99 {med[1]:.1f} max {med[2]:.1f} us, "
        f"late {med[3]:g}, rtt p50 {med[4]:.1f} p99 {med[5]:.1f} max {med[6]:.1f} us "
        f"(goal: jitter p99 <= 200 us, 0 late)"
    )


if __name__ == "__main__":
    main()
