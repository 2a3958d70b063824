"""The largest change of the robot's camera step between consecutive cycles, per motion-safety
scenario of issue #13 (the pure core, tests/service/motion_loop.py: the robot applies every
answer exactly and the step is measured on its true poses). Faults start at cycle 200 (0.8 s,
tracking at speed by then); the first IPOC far ahead comes at cycle 0. Bound: decel·τ² = 8 µm and
alpha_decel·τ² = 0.0064° a cycle with the defaults, plus the wire's rounding.

    PYTHONPATH=. python benchmarks/motion_safety_report.py
"""

from __future__ import annotations

import math

import numpy as np

from fvs_rsi.pose import make_transform
from fvs_rsi.service.core import ServiceCore
from tests.helpers import paper_settings as settings
from tests.service.motion_loop import HOLE, Loop, rist_packet
from tests.service.test_motion_safety import malformed_variants


def rist_jump(override: dict[str, float]) -> Loop:
    def packets(k: int, ipoc: int, t: np.ndarray) -> list[bytes]:
        return [rist_packet(ipoc, t, **(override if 200 <= k < 260 else {}))]

    return Loop(settings(), packets=packets)


def second_hole() -> Loop:
    second = make_transform(np.eye(3), (0.0, -0.08, 0.05)) @ HOLE
    return Loop(settings(), hole=lambda k: second if k >= 200 else HOLE)


def stop_at(k_stop: int, hard: bool = False) -> Loop:
    def before(k: int, core: ServiceCore) -> None:
        if k == k_stop:
            core.request_stop("fvs-rsi shutting down", hard)

    return Loop(settings(), before=before)


def envelope() -> Loop:
    s = settings()
    limits = s.rsi.poscorr.model_copy(update={"lower_m": (-0.012,) * 3, "upper_m": (0.012,) * 3})
    return Loop(s.model_copy(update={"rsi": s.rsi.model_copy(update={"poscorr": limits})}))


def malformed_ipocs() -> Loop:
    def packets(k: int, ipoc: int, t: np.ndarray) -> list[bytes]:
        real = rist_packet(ipoc, t)
        return [malformed_variants(ipoc)[k - 200], real] if 200 <= k < 209 else [real]

    return Loop(settings(), packets=packets)


def first_ipoc_ahead() -> Loop:
    def packets(k: int, ipoc: int, t: np.ndarray) -> list[bytes]:
        first = [rist_packet(ipoc + 1600, t)] if k == 0 else []
        return [*first, rist_packet(ipoc, t)]

    return Loop(settings(), packets=packets)


SCENARIOS = {
    "fault-free approach": (Loop(settings()), 400),
    "RIst jump +1e6 mm (60 cycles)": (rist_jump({"x_mm": 1e6}), 400),
    "RIst +1e308 (60 cycles)": (rist_jump({"y_mm": 1e308}), 400),
    "RIst -1e308 (60 cycles)": (rist_jump({"z_mm": -1e308}), 400),
    "second hole, 94 mm away, confirmed by 3 frames": (second_hole(), 600),
    "SIGTERM mid-tracking (ramped stop)": (stop_at(200), 260),
    "POSCORR envelope ±12 mm (braking reserved)": (envelope(), 400),
    "malformed IPOC variants from the robot's source": (malformed_ipocs(), 300),
    "first IPOC 400 cycles ahead": (first_ipoc_ahead(), 200),
    "hard fault (for contrast: stops at once)": (stop_at(200, hard=True), 260),
}


def main() -> None:
    print(
        "| scenario | largest step change µm (whole run / from the fault on) "
        "| largest turn change ° (whole run / from the fault on) | counters |"
    )
    print("|---|---|---|---|")
    for name, (loop, cycles) in SCENARIOS.items():
        loop.run(cycles)
        m, rad = loop.max_change()
        fm, frad = loop.max_change(from_cycle=200 if cycles > 200 else 0)
        c = loop.core.counters
        noted = {
            k: v
            for k, v in (
                ("implausible_rist", c.implausible_rist),
                ("new_holes", c.new_holes),
                ("envelope_stops", c.envelope_stops),
                ("hard_stops", c.hard_stops),
                ("ipoc_jumps", loop.core.session.jumps),
            )
            if v
        }
        print(
            f"| {name} | {m * 1e6:.3f} / {fm * 1e6:.3f} "
            f"| {math.degrees(rad):.5f} / {math.degrees(frad):.5f} | {noted or '–'} |"
        )


if __name__ == "__main__":
    main()
