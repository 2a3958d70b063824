"""The judging half of scripts/docker-test.sh: the cell config it mounts, and what the bundled
emulator's --summary JSON says about a run of ``fvs-rsi serve`` (in the container or outside).

    python3 scripts/docker_checks.py cell FILE PORT REALTIME_PRIORITY
    python3 scripts/docker_checks.py run SUMMARY CONFIG      # check 3: converged, valid, limits
    python3 scripts/docker_checks.py stop SUMMARY            # check 4: Stop = 1 ended the session
    python3 scripts/docker_checks.py timing OUTSIDE INSIDE   # answer round trips, side by side

Each judging command prints one line of detail and exits 0 (met) or 1 (not met); 2 on bad input.
Convergence is judged against the scene's ground truth: the camera where the robot's final RIst
and the paper's mount put it, against the goal D that sees the paper's hole at ``[target]``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from fvs_rsi.analysis.run_metrics import THRESHOLDS, pose_errors
from fvs_rsi.config import ConfigError, Settings, load_settings
from fvs_rsi.control.features import desired_transform
from fvs_rsi.pose import invert, pose_to_matrix
from sim import paper_scenario
from tests.reliability.checks import REJECTED_KINDS, SUMMARY_ROUNDING
from tests.reliability.serve_process import write_paper_config

CONVERGED_MM, CONVERGED_DEG, _ = THRESHOLDS[-1]
# The answer round trip in the container may be at most this much slower at p99 (issue #19).
P99_TARGET_RATIO = 1.2


def final_errors(emu: dict[str, Any], settings: Settings) -> tuple[float, float]:
    """(position mm, axis deg) of the camera at the robot's final RIst against the goal."""
    x, y, z, a, b, c = emu["final_pose"]
    t_base_cam = pose_to_matrix(x * 1e-3, y * 1e-3, z * 1e-3, a, b, c) @ (
        paper_scenario.mount_matrix()
    )
    t_cam_hole = invert(t_base_cam) @ paper_scenario.hole_in_base()
    return pose_errors(t_cam_hole, desired_transform(settings.target))


def judge_run(emu: dict[str, Any], settings: Settings) -> tuple[bool, str]:
    ctl = settings.control
    mm, deg = final_errors(emu, settings)
    # Late answers (stale_ipoc) are the timing's figure (late cycles), not a wrong answer.
    invalid = sum(emu["invalid"].get(kind, 0) for kind in REJECTED_KINDS)
    step_mm_limit = ctl.v_max * ctl.cycle_s * 1e3 + SUMMARY_ROUNDING
    step_deg_limit = ctl.w_max * ctl.cycle_s + SUMMARY_ROUNDING
    converged = mm <= CONVERGED_MM and deg <= CONVERGED_DEG
    within = emu["max_step_mm"] <= step_mm_limit and emu["max_step_deg"] <= step_deg_limit
    faults = emu["stop_kind"] in ("rsi_timeout", "motion_fault")
    detail = (
        f"final error {mm:.2f} mm / {deg:.3f} deg (converged: <= {CONVERGED_MM:g} mm / "
        f"{CONVERGED_DEG:g} deg), {invalid} invalid answers (robot's count: {emu['invalid']}), "
        f"largest step {emu['max_step_mm']} mm / {emu['max_step_deg']} deg (limits "
        f"{step_mm_limit:.4f} / {step_deg_limit:.4f}), {emu['cycles']} cycles, "
        f"{emu['late']} late, stop: {emu['stop_kind']}"
    )
    return converged and invalid == 0 and within and not faults, detail


def judge_stop(emu: dict[str, Any]) -> tuple[bool, str]:
    ok = emu["stop_kind"] == "sensor_stop" and emu["exit_code"] == 0
    return ok, f"emulator: stop {emu['stop_kind']} ({emu['stop_reason']}), exit {emu['exit_code']}"


def judge_timing(outside: dict[str, Any], inside: dict[str, Any]) -> tuple[bool, str]:
    out_us, in_us = outside["rtt_us"], inside["rtt_us"]
    ratio = in_us["p99"] / out_us["p99"]

    def line(rtt: dict[str, float]) -> str:
        return f"p50 {rtt['p50']:.0f} / p99 {rtt['p99']:.0f} / p99.9 {rtt['p999']:.0f} us"

    return ratio <= P99_TARGET_RATIO, (
        f"answer round trip (emulator): outside {line(out_us)}, in the container "
        f"{line(in_us)}: p99 ratio {ratio:.2f} (target <= {P99_TARGET_RATIO:g})"
    )


def read_summary(path: str) -> dict[str, Any]:
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: no emulator summary ({exc})") from None


def main(argv: list[str]) -> int:
    try:
        match argv:
            case ["cell", path, port, priority]:
                write_paper_config(Path(path), int(port), f"realtime_priority = {int(priority)}")
                return 0
            case ["run", summary, config]:
                ok, detail = judge_run(read_summary(summary), load_settings(config))
            case ["stop", summary]:
                ok, detail = judge_stop(read_summary(summary))
            case ["timing", outside, inside]:
                ok, detail = judge_timing(read_summary(outside), read_summary(inside))
            case _:
                print(__doc__.strip().splitlines()[2], file=sys.stderr)
                return 2
    except (ValueError, ConfigError, KeyError) as exc:
        print(f"docker_checks: {exc}", file=sys.stderr)
        return 2
    print(detail)
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
