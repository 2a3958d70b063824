"""The insertion task's targets (issue #16), measured on the bundled emulator.

Runs ``fvs-rsi demo --insert`` (KR 120 emulator over UDP on loopback, service, synthetic D435
with its default artifacts, the issue's [insertion] defaults: 20 mm/s, 0.05 m deep, 0.6 m
standoff) for the fast profile (β' = 0.01) and the paper's (β' = 0.001), each with the camera
at 30 fps, at 15 fps, and at 30 fps with a 2 s camera outage while the tool moves in. One row
per case: the result, the entry lateral error, the largest lateral and axis errors while
inserting (all from the scene's ground truth), collided, blind travel, the largest flange step
the emulator saw, the phase times, the frames the hole was locked on.

    python benchmarks/bench_insertion.py [--cases fast,paper] [--json FILE]

Each case runs in real time (about 80 s fast, 110 s paper); run it on an otherwise idle machine:
the service's answers are timed against the emulator's 4 ms clock.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

PROFILES = {"fast": (0.01, 100.0), "paper": (0.001, 140.0)}  # β', duration s
VARIANTS = [("30 fps", []), ("15 fps", ["--fps", "15"]), ("2 s outage", ["--vision-outage", "2"])]
TARGET = "entry lateral <= 1.0 mm, axis <= 0.3 deg, not collided, steps within limits"


def run_case(beta: float, duration_s: float, extra: list[str], work: Path) -> dict:
    cfg = work / "cfg.toml"
    cfg.write_text(f"[control]\nbeta_p = {beta}\nbeta_r = {beta}\n")
    out = work / "out"
    cmd = [sys.executable, "-m", "fvs_rsi", "demo", "--insert", "--config", str(cfg)]
    cmd += ["--out", str(out), "--duration", f"{duration_s:g}", "--no-plots", *extra]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=duration_s + 120)
    summary = json.loads((out / "summary.json").read_text())
    summary["exit_code"] = proc.returncode
    return summary


def row(name: str, s: dict) -> dict:
    ins = s["insertion"]
    step_limit_mm = 0.05 * 0.004 * 1e3  # v_max·τ at the defaults
    return {
        "case": name,
        "result": ins["result"],
        "reason": ins["reason"],
        "entry_lateral_mm": ins["entry_lateral_error_mm"],
        "max_lateral_mm": ins["max_lateral_error_mm"],
        "max_axis_deg": ins["max_axis_error_deg"],
        "depth_m": ins["depth_reached_m"],
        "collided": ins["collided"],
        "blind_m": ins["blind_travel_m"],
        "max_step_mm": s["service"]["max_step_mm"],
        "emulator_max_flange_step_mm": s["emulator_max_flange_step_mm"],
        "steps_within_limits": s["service"]["max_step_mm"] <= step_limit_mm
        and s["service"]["vetoed"] == 0,
        "late_packets": s["late_packets"],
        "time_s": ins["time_s"],
        # The frames the hole was locked on (control/insertion_lock.py; None: not locked).
        "lock_frames": s["insertion_believed"].get("lock_frames"),
        "exit_code": s["exit_code"],
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", default="fast,paper", help="profiles to run: fast,paper")
    parser.add_argument("--json", type=Path, help="also write the rows there")
    args = parser.parse_args()
    rows = []
    for profile in args.cases.split(","):
        beta, duration_s = PROFILES[profile]
        for variant, extra in VARIANTS:
            with tempfile.TemporaryDirectory() as tmp:
                r = row(f"{profile}, {variant}", run_case(beta, duration_s, extra, Path(tmp)))
            rows.append(r)
            print(json.dumps(r), flush=True)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=2) + "\n")
    print(f"\ntarget: {TARGET}")
    print(f"{'case':22s} {'result':9s} {'entry mm':>8s} {'lat mm':>7s} {'axis °':>7s} "
          f"{'collided':>8s} {'blind m':>7s} {'step mm':>8s}")  # fmt: skip
    for r in rows:
        print(
            f"{r['case']:22s} {r['result']:9s} {r['entry_lateral_mm'] or float('nan'):8.3f} "
            f"{r['max_lateral_mm'] or float('nan'):7.3f} {r['max_axis_deg'] or float('nan'):7.3f} "
            f"{r['collided']!s:>8s} {r['blind_m'] or 0.0:7.3f} {r['max_step_mm']:8.4f}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
