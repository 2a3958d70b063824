"""scripts/docker_checks.py, the judge of docker-test.sh: its verdicts on emulator summaries of
runs that did and did not reach the paper's goal, stopped well or not, fast or slow."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from fvs_rsi.config import Settings, load_settings
from fvs_rsi.control.features import desired_transform
from fvs_rsi.pose import invert, matrix_to_pose
from sim import paper_scenario

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("docker_checks", ROOT / "scripts/docker_checks.py")
assert _spec is not None and _spec.loader is not None
checks = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(checks)

SETTINGS = Settings()


def goal_tcp_mm_deg(offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> list[float]:
    """The TCP pose (mm, deg) at which the camera sees the paper's hole at [target]: the goal
    D = T_base_hole·T_des⁻¹, through the mount; shifted in BASE by ``offset_m``."""
    t_base_cam = paper_scenario.hole_in_base() @ invert(desired_transform(SETTINGS.target))
    t_base_tcp = t_base_cam @ invert(paper_scenario.mount_matrix())
    x, y, z, a, b, c = matrix_to_pose(t_base_tcp)
    return [(x + offset_m[0]) * 1e3, (y + offset_m[1]) * 1e3, (z + offset_m[2]) * 1e3, a, b, c]


def summary(**changes: Any) -> dict[str, Any]:
    emu = {
        "final_pose": goal_tcp_mm_deg(),
        "invalid": {},
        "max_step_mm": 0.1999,
        "max_step_deg": 0.0306,
        "cycles": 8600,
        "late": 0,
        "stop_kind": "sensor_stop",
        "stop_reason": "Stop=1 from the sensor",
        "exit_code": 0,
        "rtt_us": {"p50": 600.0, "p99": 1000.0, "p999": 2000.0, "max": 3000.0},
    }
    return emu | changes


def test_a_run_that_ends_at_the_goal_within_the_limits_passes() -> None:
    ok, detail = checks.judge_run(summary(), SETTINGS)
    assert ok, detail
    assert detail.startswith("final error 0.00 mm / 0.000 deg")


@pytest.mark.parametrize(
    "changes",
    [
        {"final_pose": goal_tcp_mm_deg((0.0, 0.0015, 0.0))},  # 1.5 mm short
        {"final_pose": list(paper_scenario.FLANGE_START_MM_DEG)},  # never moved
        {"invalid": {"malformed": 1}},
        {"max_step_mm": 0.2002},  # above v_max·τ = 0.2 mm and the summary's rounding
        {"max_step_deg": 0.1602},
        {"stop_kind": "motion_fault"},
    ],
)
def test_a_run_short_of_the_goal_rejected_or_too_fast_fails(changes: dict[str, Any]) -> None:
    ok, detail = checks.judge_run(summary(**changes), SETTINGS)
    assert not ok, detail


def test_late_answers_are_the_late_figure_not_a_rejected_answer() -> None:
    ok, detail = checks.judge_run(summary(invalid={"stale_ipoc": 3}, late=3), SETTINGS)
    assert ok and "0 invalid answers" in detail and "3 late" in detail


def test_only_a_stop_from_the_sensor_with_exit_0_is_a_clean_stop() -> None:
    assert checks.judge_stop(summary())[0]
    assert not checks.judge_stop(summary(stop_kind="rsi_timeout", exit_code=3))[0]
    assert not checks.judge_stop(summary(stop_kind=None))[0]  # ran out: nobody said Stop


def test_the_timing_target_is_p99_within_1_2_times_outside() -> None:
    outside = summary()
    slow = summary(rtt_us={"p50": 700.0, "p99": 1210.0, "p999": 2500.0, "max": 4000.0})
    assert checks.judge_timing(outside, summary())[0]
    ok, detail = checks.judge_timing(outside, slow)
    assert not ok and "p99 ratio 1.21" in detail


def test_the_cell_config_it_mounts_is_the_synthetic_paper_scene(tmp_path: Path) -> None:
    path = tmp_path / "cell.toml"
    assert checks.main(["cell", str(path), "49152", "10"]) == 0
    cell = load_settings(path)
    assert cell.vision.source == "synthetic" and cell.rsi.host == "127.0.0.1"
    assert cell.rsi.realtime_priority == 10
    assert np.allclose(cell.camera.mount.b, paper_scenario.CAMERA_MOUNT.b)


def test_bad_input_is_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert checks.main(["run", str(tmp_path / "none.json"), str(tmp_path / "none.toml")]) == 2
    assert checks.main(["nonsense"]) == 2
    assert "docker_checks" in capsys.readouterr().err
