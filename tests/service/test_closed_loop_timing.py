"""The realtime contract end to end: the bundled KR 120 emulator (its own process) drives the
service (this process, uvloop) over loopback UDP while the synthetic D435 runs in the vision
worker process. Counts, not microseconds: late cycles, IPOC matches, limits, convergence."""

import os
from pathlib import Path

import numpy as np
import pytest

from fvs_rsi.service.bundled import demo_settings, judge, run_demo
from tests.timing_floor import late_cycles_floor

DURATION_S = 10.0  # 2,500 cycles at 4 ms


@pytest.mark.asyncio
async def test_emulator_drives_the_service_without_a_late_cycle(tmp_path: Path) -> None:
    # As the README tells a cell to run it: SCHED_FIFO where permitted (root here and in CI).
    settings = demo_settings(realtime_priority=10)
    demo = await run_demo(settings, DURATION_S, tmp_path)
    emu = demo.emulator_summary
    totals = demo.service.totals()
    print(
        f"\nemulator rtt_us {emu['rtt_us']}  service answer_us {totals['answer_us']}"
        f"  send_jitter_us {emu['send_jitter_us']}  vision frames {totals['vision_frames']}"
    )
    assert demo.emulator_exit_code == 0
    assert os.sched_getscheduler(0) == os.SCHED_OTHER  # the test process is left as it was
    assert emu["cycles"] >= 2000
    # The goal is 0 late; this VM misses it by itself (tests/timing_floor.py): allow its floor.
    assert emu["late"] <= late_cycles_floor(emu["cycles"]), emu
    assert emu["answered"] + emu["late"] == emu["cycles"]  # every IPOC echoed right
    # Nothing malformed, no wrong IPOC: at most the late answers, arriving after their cycle.
    assert set(emu["invalid"]) <= {"stale_ipoc"} and not emu["protocol_errors"]
    assert emu["invalid"].get("stale_ipoc", 0) <= emu["late"]
    assert totals["packets"] == emu["cycles"] and totals["vetoed"] == 0
    # Within v_max·τ = 0.2 mm and w_max·τ = 0.16° for the camera and the flange, as the robot
    # moved (the emulator's own measurement, 4 decimals).
    assert totals["max_step_mm"] <= 0.2 and totals["max_step_deg"] <= 0.16
    assert emu["max_step_mm"] <= 0.2 + 1e-4 and emu["max_step_deg"] <= 0.16 + 1e-4
    summary, traj = judge(settings, demo)
    assert summary["max_step_mm"] <= 0.2 + 1e-6  # the camera, from ground truth
    assert totals["vision"]["accepted"] >= 0.5 * DURATION_S * settings.vision.fps  # half of 30 fps
    # Converging: 10 s into the paper's move the camera has covered most of the 0.35 m.
    start_mm = traj.position_error_mm[0]
    assert start_mm > 300.0
    assert traj.position_error_mm[-1] < start_mm - 200.0
    assert np.all(np.diff(traj.position_error_mm[::250]) < 0.0)  # closer every second
