"""One servo cycle on the 4 ms hot path: features, Jacobian + solve, limiter, RKorr conversion.

The poses are 500 samples of the paper's ideal run (fvs-rsi simulate), so both the capped and
the exponential phase of the limiter are in the mix. Each sample times a batch of cycles and
keeps the per-call mean (timer resolution and call overhead would dominate a few-µs part
otherwise); p50/p99 are over the batches. gc is frozen first, as the service does at start-up.

Besides the parts of the cycle as shipped, the numpy alternatives the floats replaced are timed
in the same run: the features as a 4x4 product T_cam_hole·T_des⁻¹ and the step as
numpy.linalg.solve on the 5x5 J.

Run: python benchmarks/bench_servo.py [--batches 2000] [--batch 20]
Target (issue 3): median full cycle <= 30 us.
"""

from __future__ import annotations

import argparse
import gc
import itertools
import statistics
import time
from collections.abc import Callable

import numpy as np

from fvs_rsi.analysis.ideal_loop import run_ideal_loop
from fvs_rsi.config import ControlConfig, TargetConfig, load_settings
from fvs_rsi.control.correction import camera_step_to_rkorr
from fvs_rsi.control.features import FeaturePoints, desired_transform, error_vector
from fvs_rsi.control.jacobian import jacobian, newton_step
from fvs_rsi.control.limiter import StepLimiter
from fvs_rsi.control.servo import FeatureServo
from fvs_rsi.pose import invert, pose_to_matrix

MOUNT = pose_to_matrix(0.08, 0.0, 0.0, 0.0, 90.0, 0.0)
T_BASE_TCP = pose_to_matrix(1.4, 0.0, 1.2, 0.0, 0.0, 0.0)


def _paper_poses(n: int) -> list[np.ndarray]:
    traj = run_ideal_loop(load_settings(None), pose_to_matrix(0.11, 0.005, 0.9, 0, 8, 27), 40.0)
    picks = np.linspace(0, len(traj.t_s) - 1, n).astype(int)
    return [pose_to_matrix(*traj.hole_pose[k]) for k in picks]


def _measure(fn: Callable[[], object], batches: int, batch: int) -> tuple[float, float]:
    """p50 and p99 in microseconds of the per-call time of ``batches`` batches."""
    for _ in range(batch * 50):
        fn()
    per_call_us = []
    clock = time.perf_counter_ns
    calls = range(batch)
    for _ in range(batches):
        t0 = clock()
        for _ in calls:
            fn()
        per_call_us.append((clock() - t0) / batch / 1e3)
    per_call_us.sort()
    return statistics.median(per_call_us), per_call_us[int(0.99 * (len(per_call_us) - 1))]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, default=2000)
    parser.add_argument("--batch", type=int, default=20)
    args = parser.parse_args()

    control, target = ControlConfig(), TargetConfig()
    poses = itertools.cycle(_paper_poses(500))
    servo = FeatureServo(control, target)
    t_des = desired_transform(target)
    t_hole_d = invert(t_des)
    points = FeaturePoints(t_des, control.axis_length)
    limiter = StepLimiter(control)
    pose = next(poses)
    p1, p2 = points.points(pose)
    e = error_vector(p1, p2)
    step = servo.step(pose)
    assert step.dp_m is not None and step.drot_rad is not None

    def full_cycle() -> None:
        s = servo.step(next(poses))
        camera_step_to_rkorr(s.dp_m, s.drot_rad, T_BASE_TCP, MOUNT, "base")  # type: ignore[arg-type]

    def features_floats() -> None:
        p1_, p2_ = points.points(pose)
        error_vector(p1_, p2_)

    def features_numpy() -> None:
        t_cam_d = pose @ t_hole_d
        t_cam_d[:3, 3] + control.axis_length * t_cam_d[:3, 2]

    cases: list[tuple[str, Callable[[], object]]] = [
        ("full cycle (servo.step + camera_step_to_rkorr)", full_cycle),
        ("  servo.step alone", lambda: servo.step(pose)),
        ("  features, floats (shipped)", features_floats),
        ("  features, numpy 4x4 product", features_numpy),
        ("  Newton step, closed form (shipped)", lambda: newton_step(p1, p2, e)),
        (
            "  Newton step, jacobian() + numpy.linalg.solve",
            lambda: np.linalg.solve(jacobian(p1, p2), e),
        ),
        ("  limiter (paper)", lambda: limiter.limit((0.1, 0.2, 0.3), (0.01, 0.02, 0.0))),
        (
            "  camera_step_to_rkorr (base)",
            lambda: camera_step_to_rkorr(step.dp_m, step.drot_rad, T_BASE_TCP, MOUNT, "base"),  # type: ignore[arg-type]
        ),
    ]
    gc.collect()
    gc.freeze()
    print(f"{'':50s} {'p50 us':>8s} {'p99 us':>8s}")
    for name, fn in cases:
        p50, p99 = _measure(fn, args.batches, args.batch)
        print(f"{name:50s} {p50:8.2f} {p99:8.2f}")


if __name__ == "__main__":
    main()
