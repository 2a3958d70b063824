"""How a wrong ``[camera.mount]`` shows in the demo's final error against the truth.

Runs ``fvs-rsi demo`` (the paper's experiment: KR 120 emulator, service, synthetic D435) with the
camera truly mounted off the mount the service believes (the paper scenario's) by a translation
along the camera's x axis (5, 10, 20 mm) or a rotation about its y axis (1, 2, 5°), and prints,
one row per case, whether and when the TRUE camera reached the goal, its final error there, and
how far the hole in BASE as the service then believes it (RIst · believed mount · view) is from
the true hole: where a tool would be sent.

    python benchmarks/bench_mount_error.py [--duration 40] [--ideal]

--ideal: the same cases on the ideal loop (``fvs-rsi simulate``'s: no lag, no noise, no clock;
seconds, and independent of the machine's load), which isolates what the mount error does to
the control law.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from fvs_rsi.analysis.ideal_loop import run_ideal_loop
from fvs_rsi.analysis.mount_error import believed_hole_error
from fvs_rsi.analysis.run_metrics import convergence_summary
from fvs_rsi.calibrate.mount_io import matrix_pose_config
from fvs_rsi.config import PoseConfig, load_settings
from fvs_rsi.pose import make_transform, pose_to_matrix, rot_y_deg
from sim import paper_scenario

CASES = [("none", 0.0, 0.0)] + [(f"{mm:g} mm", mm, 0.0) for mm in (5, 10, 20)]
CASES += [(f"{deg:g}°", 0.0, deg) for deg in (1, 2, 5)]


def true_mount(error_mm: float, error_deg: float) -> PoseConfig:
    """The paper scenario's mount, off by ``error_mm`` along camera x and ``error_deg`` about y."""
    error = make_transform(rot_y_deg(error_deg), (error_mm * 1e-3, 0.0, 0.0))
    return matrix_pose_config(paper_scenario.CAMERA_MOUNT.matrix() @ error)


def ideal_with_error(error_mm: float, error_deg: float, duration_s: float) -> dict:
    believed, true = paper_scenario.CAMERA_MOUNT, true_mount(error_mm, error_deg)
    settings = load_settings(
        None,
        camera={"mount": believed.model_dump()},
        vision={"synthetic": {"mount": true.model_dump()}},
    )
    start = pose_to_matrix(*paper_scenario.PAPER_START_HOLE_IN_CAMERA)
    traj = run_ideal_loop(settings, start, duration_s)
    out = convergence_summary(
        traj.t_s, traj.position_error_mm, traj.axis_error_deg, traj.step_mm, traj.step_deg
    )
    final = pose_to_matrix(*traj.hole_pose[-1])
    mm, deg = believed_hole_error(final, believed.matrix(), true.matrix())
    return {**out, "hole_in_base_error_mm": mm, "hole_in_base_error_deg": deg}


def demo_with_error(error_mm: float, error_deg: float, duration_s: float) -> dict:
    believed, true = paper_scenario.CAMERA_MOUNT, true_mount(error_mm, error_deg)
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
    parser.add_argument("--ideal", action="store_true", help="the ideal loop, not the demo")
    args = parser.parse_args()
    run_case = ideal_with_error if args.ideal else demo_with_error
    print(
        "| mount error | converged | time to 1 mm / 0.1° (s) | camera vs goal, truth (mm / deg) "
        "| hole in BASE as the service believes it, error (mm / deg) |"
    )
    print("|---|---|---|---|---|")
    for name, mm, deg in CASES:
        s = run_case(mm, deg, args.duration)
        t1 = s.get("time_to_1mm_0p1deg_s")
        cam = _pair(s.get("final_position_error_mm"), s.get("final_axis_error_deg"))
        hole = _pair(s.get("hole_in_base_error_mm"), s.get("hole_in_base_error_deg"))
        shown_t1 = "-" if t1 is None else f"{t1:.1f}"
        print(f"| {name} | {s.get('converged')} | {shown_t1} | {cam} | {hole} |", flush=True)


def _pair(mm: float | None, deg: float | None) -> str:
    return "-" if mm is None or deg is None else f"{mm:.2f} / {deg:.2f}"


if __name__ == "__main__":
    main()
