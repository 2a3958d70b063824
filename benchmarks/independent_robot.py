"""A minimal robot client that shares no code with fvs-rsi: the benchmark's second opinion.

Standard library only (no project import, no lxml), so a bug in the project's protocol or timing
code cannot hide in both the service and the measurement of it. On a 4 ms clock (absolute
deadlines, the last 0.3 ms busy-waited) it sends <Rob> packets in three styles a user's robot or
simulator may send (compact KUKA style; an XML declaration, TYPE=, CRLF and indentation; more
decimals and user SEND tags), waits for the answer carrying the same IPOC until the next
deadline, and follows RKorr (#RELATIVE in BASE: X Y Z added to the position, A B C to the
angles, which is what a small correction does). An answer that has not come by the next send is
late (the robot would apply nothing that cycle); Delay D counts them, as a KR C4 does.

    python benchmarks/independent_robot.py --port P --seconds S --out FILE.json
        [--host 127.0.0.1] [--start X,Y,Z,A,B,C] [--realtime-priority N]

Writes {"cycles", "late", "max_consecutive_late", "rtt_us": {"p50", "p99", "p999", "max"}}.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import socket
import time

_IPOC = re.compile(rb"<IPOC>\s*(\d+)\s*</IPOC>")
_RKORR = re.compile(rb"<RKorr\s([^>]*)/>")
_ATTR = re.compile(rb'([XYZABC])="([^"]*)"')
_STYLES = (
    '<Rob Type="KUKA"><RIst X="{0:.4f}" Y="{1:.4f}" Z="{2:.4f}" A="{3:.4f}" B="{4:.4f}" '
    'C="{5:.4f}"/><RSol X="{0:.4f}" Y="{1:.4f}" Z="{2:.4f}" A="{3:.4f}" B="{4:.4f}" '
    'C="{5:.4f}"/><Delay D="{6}"/><IPOC>{7}</IPOC></Rob>',
    '<?xml version="1.0" encoding="UTF-8"?>\r\n<Rob TYPE="KUKA">\r\n  <RIst X="{0:.4f}" '
    'Y="{1:.4f}" Z="{2:.4f}" A="{3:.4f}" B="{4:.4f}" C="{5:.4f}" />\r\n  <Delay D="{6}" />\r\n'
    "  <IPOC>{7}</IPOC>\r\n</Rob>\r\n",
    '<Rob Type="KUKA"><RIst X="{0:.6f}" Y="{1:.6f}" Z="{2:.6f}" A="{3:.6f}" B="{4:.6f}" '
    'C="{5:.6f}"/><Delay D="{6}"/><DiL>0</DiL><Digout o1="0" o2="1" o3="0"/>'
    "<IPOC>{7}</IPOC></Rob>",
)
_SPIN_S = 0.0003


def percentile(sorted_values: list[float], q: float) -> float | None:
    if not sorted_values:
        return None
    k = min(len(sorted_values) - 1, max(0, round(q / 100.0 * (len(sorted_values) - 1))))
    return sorted_values[k]


def run(host: str, port: int, seconds: float, cycle_s: float, start: list[float]) -> dict:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.connect((host, port))
    pose = list(start)
    ipoc = 1_000_000
    late = run_late = max_run = 0
    rtts: list[float] = []
    cycles = int(seconds / cycle_s)
    due = time.perf_counter() + 0.05
    for k in range(cycles):
        due += cycle_s
        while True:  # sleep most of the wait, spin the end: a robot's clock does not oversleep
            left = due - time.perf_counter()
            if left <= 0:
                break
            if left > _SPIN_S:
                time.sleep(left - _SPIN_S)
        ipoc += 4
        packet = _STYLES[k % len(_STYLES)].format(*pose, late, ipoc).encode("ascii")
        sent = time.perf_counter()
        sock.send(packet)
        answered = False
        while True:
            left = due + cycle_s - time.perf_counter()
            if left <= 0:
                break
            sock.settimeout(left)
            try:
                data = sock.recv(65535)
            except (TimeoutError, ConnectionRefusedError):
                break
            m = _IPOC.search(data)
            if m is None or int(m.group(1)) != ipoc:
                continue  # a late answer to an earlier cycle: too late to count
            rtts.append((time.perf_counter() - sent) * 1e6)
            r = _RKORR.search(data)
            if r is not None:
                values = dict(_ATTR.findall(r.group(1)))
                for i, name in enumerate(b"XYZABC"):
                    pose[i] += float(values.get(bytes([name]), b"0"))
            answered = True
            break
        if answered:
            run_late = 0
        else:
            late += 1
            run_late += 1
            max_run = max(max_run, run_late)
    rtts.sort()
    return {
        "cycles": cycles,
        "late": late,
        "max_consecutive_late": max_run,
        "rtt_us": {
            "p50": percentile(rtts, 50.0),
            "p99": percentile(rtts, 99.0),
            "p999": percentile(rtts, 99.9),
            "max": rtts[-1] if rtts else None,
        },
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, required=True)
    parser.add_argument("--seconds", type=float, required=True)
    parser.add_argument("--cycle-ms", type=float, default=4.0)
    parser.add_argument("--start", default="1400,0,1200,0,0,0", help="X,Y,Z mm, A,B,C deg")
    parser.add_argument("--realtime-priority", type=int, default=0)
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    if not args.host.startswith("127."):
        parser.error("--host: loopback only (127.0.0.0/8)")
    if args.realtime_priority > 0:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(args.realtime_priority))
        except OSError as exc:
            print(f"SCHED_FIFO {args.realtime_priority} not set: {exc}")
    start = [float(v) for v in args.start.split(",")]
    if len(start) != 6:
        parser.error("--start needs X,Y,Z,A,B,C")
    result = run(args.host, args.port, args.seconds, args.cycle_ms / 1e3, start)
    with open(args.out, "w") as f:
        json.dump(result, f)


if __name__ == "__main__":
    main()
