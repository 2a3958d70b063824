"""Vision faults: no frames for 2 s, frames of low quality, outlier poses (pure closed loop,
exact) and the vision worker process killed mid-run (the real loop over UDP).

What the supervisor must do (fvs_rsi.control.supervisor): once the hole pose is older than
[vision] max_age_s (0.2 s) the step ramps down at [safety] decel (0.5 m/s²: from 50 mm/s to
zero in 0.1 s), holds zero, and ramps up again at decel when good poses return; a doubtful frame
(low quality, a jump from the estimate) is not used and is counted.
"""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest

from fvs_rsi.service.bundled import demo_settings
from fvs_rsi.service.runner import Service
from tests.reliability import checks
from tests.reliability.pure_loop import Camera, PureRun, VisionFaults, run_pure_loop
from tests.reliability.udp_runs import Session, run_sessions

# SCHED_FIFO where permitted (root here and in CI), as a cell runs it: the service at 10, the
# emulator at 20 (see tests/service/test_closed_loop_timing.py). The pure runs ignore it.
SETTINGS = demo_settings(realtime_priority=10)
TAU = SETTINGS.control.cycle_s
MAX_AGE_S = SETTINGS.vision.max_age_s
RAMP_S = SETTINGS.control.v_max / SETTINGS.safety.decel  # 0.1 s from v_max to zero
DURATION_S = 7.0


def pure_checks(run: PureRun) -> checks.SentSteps:
    assert run.halt is None and run.robot.late == 0
    steps = checks.sent_steps(run.core.records, SETTINGS)
    checks.assert_within_limits(steps, SETTINGS)
    checks.assert_smooth(steps, SETTINGS)
    checks.assert_robot_never_jumps_up(run.robot_camera_mm, SETTINGS)
    assert run.core.counters.vetoed == 0
    return steps


def first_time(steps: checks.SentSteps, after_s: float, states: set[str]) -> float:
    i = next(i for i in steps.after(after_s) if steps.state[i] in states)
    return float(steps.t_s[i])


def ramp_figures(steps: checks.SentSteps, start_s: float, end_s: float) -> dict[str, float]:
    """How far the camera travelled blind from the fault to standstill (mm), and when."""
    window = steps.after(start_s)
    stopped = next(i for i in window if steps.speed_mm[i] == 0.0)
    blind_mm = float(steps.camera_mm[window[0] : stopped].sum())
    return {
        "stopped_after_s": round(float(steps.t_s[stopped]) - start_s, 3),
        "blind_travel_mm": round(blind_mm, 2),
    }


def test_two_seconds_without_frames(figures) -> None:
    start, end = 2.0, 4.0
    run = run_pure_loop(SETTINGS, DURATION_S, Camera(faults=VisionFaults(blackout=(start, end))))
    steps = pure_checks(run)
    # The last frame before the blackout was captured just before 2.0 s: the pose turns stale
    # max_age later, the step is zero RAMP_S after that, and stays zero until frames return.
    ramp_start = first_time(steps, start, {"ramping"})
    assert start + MAX_AGE_S - 0.05 <= ramp_start <= start + MAX_AGE_S + 0.01
    # A ramp, not a stop: the camera's step falls by decel·τ² from the last one sent. (The TCP's
    # may fall by up to 9 µm more: the rotation ramps down too, and the TCP swings on the
    # 80 mm mount by what the camera turns.)
    k = int(np.searchsorted(steps.t_s, ramp_start))
    dv_mm = SETTINGS.safety.decel * SETTINGS.control.cycle_s**2 * 1e3
    assert steps.camera_mm[k - 1] > 0.15
    assert steps.camera_mm[k] >= steps.camera_mm[k - 1] - dv_mm - checks.WIRE_M * 1e3
    held = steps.after(ramp_start + RAMP_S + 0.01)
    held = held[steps.t_s[held] < end]
    assert held.size > 300 and np.all(steps.speed_mm[held] == 0.0)
    assert {steps.state[i] for i in held} == {"holding"}
    speed = checks.speed_before(steps, start)
    recovery = checks.recovery_s(steps, end, speed)
    # The first frame after the blackout arrives 30 ms later; then a ramp-up of RAMP_S.
    assert recovery is not None and recovery <= 0.03 + RAMP_S + 0.02
    conv = checks.assert_converging(steps, SETTINGS, end + recovery, rate_mm_s=20.0)
    figures.update(
        scenario="vision: 2 s without frames (pure)",
        cycles=run.cycles,
        late=run.robot.late,
        rejected="no frames for 2 s",
        recovery_s=round(recovery, 3),
        **ramp_figures(steps, ramp_start, end),
        **checks.step_figures(steps),
        **conv,
    )


@pytest.mark.parametrize("every", [1, 2])
def test_frames_of_low_quality(every: int, figures) -> None:
    start, end = 2.0, 3.0 if every == 1 else 4.0
    faults = VisionFaults(low_quality=(start, end), low_quality_every=every)
    run = run_pure_loop(SETTINGS, DURATION_S, Camera(faults=faults))
    steps = pure_checks(run)
    low = run.observations["low_quality"]
    frames_in_window = round((end - start) * 30)
    assert abs(low - frames_in_window / every) <= 1
    assert run.core.fusion.counts["low_quality"] == low
    tracked = steps.after(0.5)
    if every == 1:
        # A second of doubtful frames is a second without a pose: ramp down, hold, resume.
        assert "holding" in {steps.state[i] for i in steps.after(start)}
        recovery = checks.recovery_s(steps, end, checks.speed_before(steps, start))
        assert recovery is not None and recovery <= 0.03 + RAMP_S + 0.02
        name = "vision: 1 s of low-quality frames (pure)"
    else:
        # Every other frame good: the pose never gets older than two frame periods; the servo
        # does not even slow down.
        assert {steps.state[i] for i in tracked} == {"tracking"}
        recovery = 0.0
        name = "vision: every 2nd frame low quality for 2 s (pure)"
    figures.update(
        scenario=name,
        cycles=run.cycles,
        late=run.robot.late,
        rejected=f"{low} frames below min_quality",
        recovery_s=round(recovery, 3),
        **checks.step_figures(steps),
        **checks.assert_converging(steps, SETTINGS, end + recovery, rate_mm_s=20.0),
    )


@pytest.mark.parametrize("burst", [1, 2])
def test_outlier_poses_are_refused_without_a_hitch(burst: int, figures) -> None:
    faults = VisionFaults(outliers_at=(2.0, 3.5), outlier_burst=burst)
    clean = run_pure_loop(SETTINGS, 5.0, Camera())
    run = run_pure_loop(SETTINGS, 5.0, Camera(faults=faults))
    steps = pure_checks(run)
    assert run.observations["outlier"] == 2 * burst == run.core.fusion.counts["outlier"]
    assert {steps.state[i] for i in steps.after(0.5)} == {"tracking"}  # no ramp at all
    # The refused frame changes nothing but which noisy frame the estimate came from.
    drift_mm = float(np.linalg.norm(run.robot.state.t_cmd[:3, 3] - clean.robot.state.t_cmd[:3, 3]))
    assert drift_mm * 1e3 < 0.5
    figures.update(
        scenario=f"vision: {burst} outlier frame(s) 5 cm off, twice (pure)",
        cycles=run.cycles,
        late=run.robot.late,
        rejected=f"{run.observations['outlier']} outliers",
        recovery_s=0.0,
        drift_vs_clean_mm=round(drift_mm * 1e3, 4),
        **checks.step_figures(steps),
    )


def test_three_agreeing_outliers_move_the_estimate_smoothly(figures) -> None:
    """By design (fvs_rsi.control.fusion) frames that jump together are a moved hole, not
    outliers: after confirm_frames (3) the estimate follows them. The step stays within the
    limits and its magnitude never jumps; its direction turns towards the new estimate."""
    faults = VisionFaults(outliers_at=(2.0,), outlier_burst=3)
    run = run_pure_loop(SETTINGS, 4.0, Camera(faults=faults))
    steps = pure_checks(run)
    assert run.observations["outlier"] >= 2
    vector_change_um = _max_step_vector_change_um(steps)
    figures.update(
        scenario="vision: 3 agreeing frames 5 cm off (accepted as a moved hole) (pure)",
        cycles=run.cycles,
        late=run.robot.late,
        rejected=f"{run.observations['outlier']} outliers, then accepted",
        max_vector_change_um=round(vector_change_um, 1),
        **checks.step_figures(steps),
    )


def _max_step_vector_change_um(steps: checks.SentSteps) -> float:
    """The largest change of the TCP's translation step (as a vector, BASE) between cycles."""
    pos = np.array([t[:3, 3] for t in steps.t_base_tcp])
    moves = np.diff(pos, axis=0)
    return float(np.linalg.norm(np.diff(moves, axis=0), axis=1).max()) * 1e6


# --- the real worker process, killed ------------------------------------------------------------


@pytest.mark.asyncio
async def test_vision_worker_killed_mid_run(tmp_path: Path, figures) -> None:
    killed: dict[str, float] = {}

    def kill_once(service: Service, elapsed_s: float) -> None:
        if not killed and elapsed_s >= 1.5:
            assert service.vision is not None and service.vision.pid is not None
            os.kill(service.vision.pid, signal.SIGKILL)
            killed["t_s"] = time.monotonic()

    run = await run_sessions(SETTINGS, tmp_path, [Session(8.0)], on_progress=kill_once)
    emu = run.sessions[0].emu
    assert run.exit_code == 0 and run.sessions[0].exit_code == 0 and not emu["stopped"]
    totals = run.totals
    assert totals["worker_restarts"] == 1 and totals["vetoed"] == 0
    steps = checks.sent_steps(run.records, SETTINGS)
    robot = checks.robot_side(tmp_path / "session0" / "emulator_trajectory.csv", SETTINGS)
    checks.assert_within_limits(steps, SETTINGS)
    checks.assert_smooth(steps, SETTINGS, emu["setup"]["ipoc_step"], robot.late_ipocs)
    checks.assert_emulator_within_limits(emu, SETTINGS)
    checks.assert_robot_never_jumps_up(robot.camera_mm, SETTINGS)
    t_kill = killed["t_s"]
    assert steps.state[int(steps.after(t_kill)[0]) - 1] == "tracking"
    # The pose goes stale, the step ramps down and holds until the restarted worker sees again.
    ramp_start = first_time(steps, t_kill, {"ramping", "holding"})
    assert ramp_start <= t_kill + MAX_AGE_S + 0.1
    resumed = first_time(steps, ramp_start, {"tracking"})
    recovery = checks.recovery_s(steps, resumed, checks.speed_before(steps, t_kill))
    assert recovery is not None
    conv = checks.assert_converging(steps, SETTINGS, resumed + recovery)
    figures.update(
        scenario="vision worker process killed (SIGKILL), restarted",
        cycles=emu["cycles"],
        late=emu["late"],
        rejected=f"worker restarts {totals['worker_restarts']}",
        pose_lost_for_s=round(resumed - t_kill, 2),
        recovery_s=round(resumed - t_kill + recovery, 3),
        rtt_p99_us=emu["rtt_us"]["p99"],
        **ramp_figures(steps, ramp_start, resumed),
        **checks.step_figures(steps, emu["setup"]["ipoc_step"], robot.late_ipocs),
        **conv,
    )
