"""How a wrong ``[camera.mount]`` shows in the demo's final error against the truth.

Runs ``fvs-rsi demo`` (the paper's experiment: KR 120 emulator, service, synthetic D435) with the
camera truly mounted off the mount the service believes (the paper scenario's) by a translation
along the camera's x axis (5, 10, 20 mm) or a rotation about its y axis (1, 2, 5°), and prints,
one row per case, whether and when the TRUE camera reached the goal, its final error there, and
how far the hole in BASE as the service then believes it (RIst · believed mount · view) is from
the true hole: where a tool would be sent.

    python benchmarks/bench_mount_error.py [--duration 40]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from fvs_rsi.calibrate.mount_io import matrix_pose_config, pose_config_matrix
from fvs_rsi.pose import make_transform, rot_y_deg
from sim import paper_scenario

CASES = [("none", 0.0, 0.0)] + [(f"{mm:g} mm", mm, 0.0) for mm in (5, 10, 20)]
CASES += [(f"{deg:g}°", 0.0, deg) for deg in (1, 2, 5)]


def demo_with_error(error_mm: float, error_deg: float, duration_s: float) -> dict:
    believed = paper_scenario.CAMERA_MOUNT
    error = make_transform(rot_y_deg(error_deg), (error_mm * 1e-3, 0.0, 0.0))
    true = matrix_pose_config(pose_config_matrix(believed) @ error)
    table = lambda p: ", ".join(f"{k} = {getattr(p, k)!r}" for k in "xyzabc")  # noqa: E731
    with tempfile.TemporaryDirectory() as tmp:
        config = Path(tmp) / "config.toml"
        config.write_text(
            f"[camera]\nmount = {{ {table(believed)} }}\n"
            f'[vision]\nsource = "synthetic"\n'
            f"[vision.synthetic]\nmount = {{ {table(true)} }}\n"
        )
        out = Path(tmp) / "demo"
        cmd = [sys.executable, "-m", "fvs_rsi", "demo", "--config", str(config), "--out", str(out)]
        cmd += ["--no-plots", "--duration", f"{duration_s:g}"]
        subprocess.run(cmd, capture_output=True, check=False)
        path = out / "summary.json"
        return json.loads(path.read_text()) if path.is_file() else {}  # {}: the demo failed


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=40.0, help="robot time per demo, s")
    args = parser.parse_args()
    print(
        "| mount error | converged | time to 1 mm / 0.1° (s) | camera vs goal, truth (mm / deg) "
        "| hole in BASE as the service believes it, error (mm / deg) |"
    )
    print("|---|---|---|---|---|")
    for name, mm, deg in CASES:
        s = demo_with_error(mm, deg, args.duration)
        t1 = s.get("time_to_1mm_0p1deg_s")
        cam = _pair(s.get("final_position_error_mm"), s.get("final_axis_error_deg"))
        hole = _pair(s.get("hole_in_base_error_mm"), s.get("hole_in_base_error_deg"))
        shown_t1 = "-" if t1 is None else f"{t1:.1f}"
        print(f"| {name} | {s.get('converged')} | {shown_t1} | {cam} | {hole} |", flush=True)


def _pair(mm: float | None, deg: float | None) -> str:
    return "-" if mm is None or deg is None else f"{mm:.2f} / {deg:.2f}"


if __name__ == "__main__":
    main()
