"""``fvs-rsi demo --insert`` end to end (issue #16): the bundled emulator over real UDP on
loopback, the synthetic D435 in its worker, a 2 s camera outage while moving in; judged on the
scene's ground truth. Fast profile (β' = 0.01) and 45 mm/s so that it takes under a minute."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

FIELDS = {
    "result", "reason", "depth_reached_m", "entry_lateral_error_mm", "max_lateral_error_mm",
    "max_axis_error_deg", "blind_travel_m", "collided", "time_s",
}  # fmt: skip


def test_demo_insert_inserts_without_collision_and_stops_after_retract(tmp_path: Path) -> None:
    cfg = tmp_path / "fast.toml"
    cfg.write_text("[control]\nbeta_p = 0.01\nbeta_r = 0.01\n[insertion]\nspeed_m_s = 0.045\n")
    out = tmp_path / "out"
    proc = subprocess.run(
        [
            sys.executable, "-m", "fvs_rsi", "demo", "--insert", "--config", str(cfg),
            "--out", str(out), "--duration", "55", "--vision-outage", "2",
        ],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    summary = json.loads((out / "summary.json").read_text())
    ins = summary["insertion"]
    assert set(ins) == FIELDS
    assert proc.returncode == 0, (ins, proc.stderr[-1500:])
    assert ins["result"] == "inserted" and ins["reason"] is None and not ins["collided"]
    assert ins["entry_lateral_error_mm"] <= 1.0 and ins["max_axis_error_deg"] <= 0.3
    assert ins["depth_reached_m"] >= 0.049
    assert ins["blind_travel_m"] > 0.3  # nearer than 0.3 m the camera saw nothing
    assert list(ins["time_s"]) == ["approach", "aligned", "insert", "dwell", "retract", "done"]
    assert summary["insertion_believed"]["result"] == "inserted"
    # The outage lay inside the insert phase (the tool moving in), and frames came and were
    # hidden in it; how many depends on the rate the loaded machine rendered at (16–30 fps).
    outage, t = summary["vision_outage"], ins["time_s"]
    insert_start_s = t["approach"] + t["aligned"]
    assert insert_start_s <= outage["start_s"] <= insert_start_s + t["insert"] - 2.0
    assert outage["frames_lost"] > 0
    assert summary["emulator_stop_reason"].endswith("insertion done")
    assert summary["service"]["vetoed"] == 0 and summary["service"]["hard_stops"] == 0
    limit_mm = 0.05 * 0.004 * 1e3
    assert summary["emulator_max_flange_step_mm"] <= limit_mm + 1e-3
    for png in ("insertion_lateral.png", "insertion_depth.png"):
        assert (out / png).stat().st_size > 10_000


@pytest.mark.parametrize(
    "args",
    [
        ["--vision-outage", "2"],
        ["--insert", "--vision-outage", "0"],
        ["--insert", "--duration", "0"],
    ],
)
def test_bad_demo_flags_exit_2_with_one_line(tmp_path: Path, args: list[str]) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "fvs_rsi", "demo", "--out", str(tmp_path / "o"), *args],
        capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
