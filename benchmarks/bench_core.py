"""Per-packet cost of the service core (no sockets): parse, fusion, servo, supervisor, step→RKorr,
the last check, build — ServiceCore.on_datagram on the paper's move, the robot following each
answer exactly and the camera seeing the truth every 8th cycle.

``--no-hole``: the same packets with the camera never seeing the hole (what ``serve`` without
vision does: parse, session, RIst gate, a zero answer from the waiting supervisor), against
which the servo's cycles tell what the control work costs.

``--insertion``: the same move with ``[insertion]`` on (issue 16: the hook's per-cycle work,
the hole lock; the approach and alignment at the standoff, then the start of the blind insert
over the default 3000 cycles), the settings tests/service/test_insertion_core.py runs the task
with.

Printed: p50/p99 hot (back to back), "cold" (after a 4 ms sleep, as in the service, where
this VM's caches have gone cold) and "warm" (keep-warm as the service does it, ``--keep-warm
LEAD_US``: a sleep to LEAD_US before the packet is due, the previous packet replayed on a shadow
core (service/keep_warm.py's Rehearsal), a busy spin to the due time, then the packet), 3 runs
and their medians; wall clock (perf_counter) and the
thread's CPU time (thread_time: what another process on the same core does not add to it, so
the figure to compare on a loaded machine).

    python benchmarks/bench_core.py [--cycles 3000] [--runs 3] [--insertion | --no-hole]
        [--keep-warm 500]
"""

from __future__ import annotations

import argparse
import gc
import statistics
import time
from collections.abc import Callable

import numpy as np

from fvs_rsi.config import PoscorrLimits, Settings
from fvs_rsi.control.rkorr import apply_relative_correction
from fvs_rsi.pose import invert, matrix_to_pose
from fvs_rsi.protocol import CartesianPose, RobotFrame, build_rob, parse_sen
from fvs_rsi.service.core import ServiceCore
from fvs_rsi.service.keep_warm import Rehearsal
from sim import paper_scenario


def paper_settings(insertion: bool = False) -> Settings:
    """The defaults with the paper's camera mount; ``insertion``: the task on, as its tests run
    it (β' = 0.01, 45 mm/s, a POSCORR box wide enough for the way in)."""
    s = Settings()
    s = s.model_copy(
        update={"camera": s.camera.model_copy(update={"mount": paper_scenario.CAMERA_MOUNT})}
    )
    if not insertion:
        return s
    wide = PoscorrLimits(lower_m=(-1.2, -1.2, -1.2), upper_m=(1.2, 1.2, 1.2))
    return s.model_copy(
        update={
            "control": s.control.model_copy(update={"beta_p": 0.01, "beta_r": 0.01}),
            "insertion": s.insertion.model_copy(update={"enabled": True, "speed_m_s": 0.045}),
            "rsi": s.rsi.model_copy(update={"poscorr": wide}),
        }
    )


def drive(
    cycles: int,
    answer: Callable[[ServiceCore, bytes, float], bytes],
    insertion: bool = False,
    sees_hole: bool = True,
    rehearsal: Rehearsal | None = None,
) -> None:
    """The paper's move through a fresh core: ``answer(core, packet, now_s)`` gives each
    packet's answer (``core.on_datagram``, timed or recorded by the caller); the robot applies
    it, and the camera sees the truth every 8th cycle (with ``insertion``: when it is at least
    the D435's 0.3 m from the hole; ``sees_hole`` False: never); ``rehearsal`` is told of each
    observation too."""
    core = ServiceCore(paper_settings(insertion))
    mount = paper_scenario.mount_matrix()
    hole = paper_scenario.hole_in_base()
    t = paper_scenario.flange_start_matrix()
    for k in range(cycles):
        seen = invert(t @ mount) @ hole
        if sees_hole and k % 8 == 0 and (not insertion or seen[2, 3] > 0.3):
            core.on_observation(k * 0.004, True, seen, 0.95)
            if rehearsal is not None:
                rehearsal.note_observation(k * 0.004, True, seen, 0.95)
        x, y, z, a, b, c = matrix_to_pose(t)
        rist = CartesianPose(x * 1e3, y * 1e3, z * 1e3, a, b, c)
        # IPOCs from 4 on: 0 is refused (not a cycle number)
        packet = build_rob(RobotFrame(ipoc=str(4 * (k + 1)), rist=rist, delay=0))
        korr = parse_sen(answer(core, packet, k * 0.004)).rkorr
        t = apply_relative_correction(
            t, np.array(korr.as_tuple()[:3]) * 1e-3, korr.as_tuple()[3:], "base"
        )


def one_run(
    cycles: int, sleep_s: float, insertion: bool, sees_hole: bool = True, lead_s: float = 0.0
) -> tuple[float, float, float, float]:
    """p50, p99 wall and p50, p99 CPU (µs) of one packet through the core, each after a
    ``sleep_s`` pause (``lead_s`` > 0: of which the last ``lead_s`` are keep-warm's rehearsal
    and spin instead)."""
    times_ns = []
    cpu_ns = []
    rehearsal = Rehearsal(ServiceCore(paper_settings(insertion)))

    def timed(core: ServiceCore, packet: bytes, now_s: float) -> bytes:
        if lead_s:
            due_ns = time.perf_counter_ns() + int(sleep_s * 1e9)
            time.sleep(sleep_s - lead_s)
            rehearsal.run()
            while time.perf_counter_ns() < due_ns:
                pass
        elif sleep_s:
            time.sleep(sleep_s)
        c0 = time.thread_time_ns()
        t0 = time.perf_counter_ns()
        reply = core.on_datagram(packet, now_s)
        times_ns.append(time.perf_counter_ns() - t0)
        cpu_ns.append(time.thread_time_ns() - c0)
        assert reply is not None
        if lead_s:
            rehearsal.note(packet, now_s)
        return reply.payload

    drive(cycles, timed, insertion, sees_hole, rehearsal if lead_s else None)
    us = np.array(times_ns[100:]) / 1e3
    cpu_us = np.array(cpu_ns[100:]) / 1e3
    return (
        float(np.percentile(us, 50)),
        float(np.percentile(us, 99)),
        float(np.percentile(cpu_us, 50)),
        float(np.percentile(cpu_us, 99)),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=3000)
    parser.add_argument("--runs", type=int, default=3)
    which = parser.add_mutually_exclusive_group()
    which.add_argument("--insertion", action="store_true", help="with [insertion] on")
    which.add_argument("--no-hole", action="store_true", help="the camera never sees the hole")
    parser.add_argument(
        "--keep-warm",
        type=int,
        default=500,
        metavar="LEAD_US",
        help="the warm figure's rehearsal this long before the packet (0: no warm figure)",
    )
    args = parser.parse_args()
    gc.collect()
    gc.freeze()
    cases = [("hot", 0.0, 0.0), ("cold", 0.004, 0.0)]
    if args.keep_warm:
        cases.append(("warm", 0.004, args.keep_warm * 1e-6))
    for name, sleep_s, lead_s in cases:
        runs = [
            one_run(args.cycles, sleep_s, args.insertion, not args.no_hole, lead_s)
            for _ in range(args.runs)
        ]
        for p50, p99, cpu50, cpu99 in runs:
            print(
                f"{name:<5} p50 {p50:7.1f} us  p99 {p99:7.1f} us"
                f"   cpu p50 {cpu50:7.1f} us  p99 {cpu99:7.1f} us"
            )
        med = [statistics.median(r[i] for r in runs) for i in range(4)]
        print(
            f"{name:<5} median of {args.runs}: p50 {med[0]:.1f} us  p99 {med[1]:.1f} us"
            f"   cpu p50 {med[2]:.1f} us  p99 {med[3]:.1f} us"
        )


if __name__ == "__main__":
    main()
