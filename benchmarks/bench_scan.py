"""Wall time of the offline scan of the paper's default grid (144 viewpoints, 10 frames each).

Runs ``fvs-rsi scan`` (offline, synthetic D435, 2 processes, no plots) --runs times and prints
each wall time (the summary's wall_time_s: grid, rendering, detection, process start-up) and
their median; then the detection time per frame of a few viewpoints, which shows where the time
goes (the goal: the whole grid in under a minute on a 2-core machine).

    python benchmarks/bench_scan.py [--runs 3] [--frames 10]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from fvs_rsi.config import VisionConfig
from fvs_rsi.scan.grid import Viewpoint
from fvs_rsi.vision.detector import detect_hole
from sim.scan_cell import SyntheticViewpointCamera

PROBES = (
    Viewpoint(0.3, 0.0, 0.0, 0.0),
    Viewpoint(0.3, 0.15, -10.0, 0.0),
    Viewpoint(0.6, 0.15, 0.0, 0.0),
    Viewpoint(1.2, 0.45, 10.0, 10.0),
)


def scan_once(frames: int) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "scan"
        cmd = [sys.executable, "-m", "fvs_rsi", "scan", "--no-plots", "--out", str(out)]
        subprocess.run([*cmd, "--frames", str(frames)], check=False, capture_output=True)
        return json.loads((out / "summary.json").read_text())


def detect_ms(vp: Viewpoint, frames: int = 3) -> float:
    camera = SyntheticViewpointCamera(VisionConfig())
    t_base_cam = camera.t_base_hole() @ vp.t_hole_cam()
    reference = t_base_cam[:3, :3].T @ np.array([0.0, 0.0, -1.0])
    times = []
    for frame in camera(t_base_cam, frames, seed=1):
        t0 = time.perf_counter()
        detect_hole(frame.depth, frame.intrinsics, reference, depth_units_m=frame.depth_units_m)
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--frames", type=int, default=10)
    args = parser.parse_args()
    walls = []
    for k in range(args.runs):
        s = scan_once(args.frames)
        walls.append(s["wall_time_s"])
        print(
            f"run {k + 1}: {s['viewpoints']} viewpoints x {s['frames']} frames in "
            f"{s['wall_time_s']:.1f} s; recommended {s['recommended']}",
            flush=True,
        )
    print(f"median wall time: {statistics.median(walls):.1f} s over {args.runs} runs")
    for vp in PROBES:
        print(
            f"detection at d {vp.d_m:g} m, l {vp.l_m:g} m, theta {vp.theta_deg:g}, "
            f"phi {vp.phi_deg:g} deg: {detect_ms(vp):.0f} ms a frame (median of 3)"
        )


if __name__ == "__main__":
    main()
