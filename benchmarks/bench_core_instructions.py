"""Instructions a packet through ServiceCore.on_datagram, counted by valgrind's callgrind: a
figure that does not move with the machine's load, for before/after comparisons.

bench_core's packets (the paper's move, the robot following each answer, the camera every 8th
cycle) are recorded once, natively; then a fresh core answers the first N and the first 3·N of
them under callgrind, and the difference over 2·N packets is the cost of one (start-up, imports
and the replay's own loop cancel out but for a few instructions a packet).

    python benchmarks/bench_core_instructions.py [--cycles 1000] [--no-hole]
        (about a minute; needs valgrind)

``--cycles 300`` counts packets 300–900, all with the step capped at v_max·τ (the approach's
linear phase, packets 28–901); the default's 1000–3000 are the exponential tail. ``--no-hole``:
the camera never sees the hole (bench_core's ``--no-hole``: ``serve`` without vision).
"""

from __future__ import annotations

import argparse
import pickle
import re
import subprocess
import sys
import tempfile
from pathlib import Path

from bench_core import drive, paper_settings

from fvs_rsi.service.core import ServiceCore

Packet = tuple[list[tuple[float, bool, object, float]], bytes, float]


def record(cycles: int, sees_hole: bool = True) -> list[Packet]:
    """Each packet with the camera observations handed in before it."""
    packets: list[Packet] = []
    observations: list[tuple[float, bool, object, float]] = []
    observe = ServiceCore.on_observation

    def spy(self: ServiceCore, *obs: object) -> str:
        observations.append(obs)  # type: ignore[arg-type]
        return observe(self, *obs)  # type: ignore[arg-type]

    def answer(core: ServiceCore, packet: bytes, now_s: float) -> bytes:
        packets.append((list(observations), packet, now_s))
        observations.clear()
        reply = core.on_datagram(packet, now_s)
        assert reply is not None
        return reply.payload

    ServiceCore.on_observation = spy  # type: ignore[method-assign]
    try:
        drive(cycles, answer, sees_hole=sees_hole)
    finally:
        ServiceCore.on_observation = observe  # type: ignore[method-assign]
    return packets


def replay(path: Path, count: int) -> None:
    core = ServiceCore(paper_settings())
    with path.open("rb") as f:
        packets: list[Packet] = pickle.load(f)
    for observations, packet, now_s in packets[:count]:
        for obs in observations:
            core.on_observation(*obs)  # type: ignore[arg-type]
        core.on_datagram(packet, now_s)


def instructions(path: Path, count: int) -> int:
    run = subprocess.run(
        ["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", sys.executable,
         __file__, "--replay", str(path), "--count", str(count)],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    match = re.search(r"Collected : (\d+)", run.stderr)
    if match is None:
        raise RuntimeError(f"no instruction count from callgrind:\n{run.stderr[-2000:]}")
    return int(match.group(1))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=1000)
    parser.add_argument("--no-hole", action="store_true", help="the camera never sees the hole")
    parser.add_argument("--replay", type=Path, help=argparse.SUPPRESS)
    parser.add_argument("--count", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.replay is not None:
        replay(args.replay, args.count)
        return
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "packets.pickle"
        with path.open("wb") as f:
            pickle.dump(record(3 * args.cycles, not args.no_hole), f)
        n, n3 = (instructions(path, k * args.cycles) for k in (1, 3))
    print(f"instructions a packet: {(n3 - n) / (2 * args.cycles):,.0f}")


if __name__ == "__main__":
    main()
