"""Accuracy and speed of the hole detector on synthetic D435 frames (prints a table).

"Found" counts what the service would use: found with quality >= [vision] min_quality (0.5);
the table also gives the low-quality finds the service would drop.

Views over the paper's scan ranges: the camera 0.3–1.2 m from the wall along the hole axis,
0–0.45 m off it, tilted θ, φ in [−10°, 10°] (and rolled ±20° about its optical axis), noise and
artifacts on (sim.d435.DepthArtifacts defaults), hole radius 20 mm in a 10 mm thick 2 x 2 m wall,
a back wall 0.5 m behind. Per distance band: detection rate where the hole is fully in view,
median and p95 centre and axis errors. Then 0.6 m head-on, views of a wall without a hole (any
"found" is false), and the detection time.

    python benchmarks/bench_vision.py [--views 400] [--seed 1]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from fvs_rsi.config import SyntheticVisionConfig, VisionConfig
from fvs_rsi.pose import abc_to_matrix, angle_between_deg, invert
from fvs_rsi.vision.detector import detect_hole
from sim.d435 import SyntheticD435
from sim.scene import BASE_DOWN, Scene, scene_from_config

BANDS_M = ((0.3, 0.5), (0.5, 0.7), (0.7, 0.9), (0.9, 1.2))
MIN_QUALITY = VisionConfig().min_quality


def camera_pose(
    t_world_hole: np.ndarray,
    dist_m: float,
    lateral_m: tuple[float, float],
    tilt_deg: tuple[float, float],
    roll_deg: float,
) -> np.ndarray:
    """Camera looking along the hole axis from dist_m in front, shifted laterally in the wall's
    plane, then tilted about its own x and y axes and rolled about z."""
    r_hole = t_world_hole[:3, :3]
    # Upright camera: optical axis = hole axis, image down (camera y) = the hole's x (down).
    r0 = np.column_stack((-r_hole[:, 1], r_hole[:, 0], r_hole[:, 2]))
    r = r0 @ abc_to_matrix(roll_deg, tilt_deg[1], tilt_deg[0])
    centre = t_world_hole[:3, 3]
    pos = centre - dist_m * r_hole[:, 2] + lateral_m[0] * r_hole[:, 0] + lateral_m[1] * r_hole[:, 1]
    t = np.eye(4)
    t[:3, :3] = r
    t[:3, 3] = pos
    return t


def random_view(rng: np.random.Generator, t_world_hole: np.ndarray) -> tuple[float, np.ndarray]:
    dist = rng.uniform(0.3, 1.2)
    rho, phi = 0.45 * math.sqrt(rng.uniform()), rng.uniform(0, 2 * math.pi)
    tilt = tuple(rng.uniform(-10.0, 10.0, 2))
    pose = camera_pose(
        t_world_hole, dist, (rho * math.cos(phi), rho * math.sin(phi)), tilt, rng.uniform(-20, 20)
    )
    return dist, pose


def measure(cam: SyntheticD435, scene: Scene, t_world_cam: np.ndarray) -> dict:
    frame = cam.render(scene, t_world_cam)
    ref = invert(t_world_cam)[:3, :3] @ np.array(BASE_DOWN)
    t0 = time.perf_counter()
    det = detect_hole(frame.depth, frame.intrinsics, ref, depth_units_m=frame.depth_units_m)
    out = {"time_ms": (time.perf_counter() - t0) * 1e3, "any": det.found}
    # What the service would use: found with quality at or above [vision] min_quality.
    out["found"] = det.found and det.score >= MIN_QUALITY
    out["visible"] = frame.hole_visible
    out["clear"] = frame.rim_clear
    if det.found and frame.t_cam_hole is not None:
        out["score"] = det.score
        truth = frame.t_cam_hole
        out["centre_mm"] = float(np.linalg.norm(det.t_cam_hole[:3, 3] - truth[:3, 3])) * 1e3
        out["axis_deg"] = angle_between_deg(det.t_cam_hole[:3, 2], truth[:3, 2])
        out["x_deg"] = angle_between_deg(det.t_cam_hole[:3, 0], truth[:3, 0])
    return out


def _rate(views: list[dict]) -> str:
    if not views:
        return "-"
    found = sum(1 for r in views if r["found"])
    return f"{found}/{len(views)} = {100.0 * found / len(views):.1f} %"


def _pct(values: list[float], q: float) -> str:
    return f"{np.percentile(values, q):.2f}" if values else "-"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--views", type=int, default=400)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    scene = scene_from_config(SyntheticVisionConfig())
    t_world_hole = scene.t_world_hole(0)
    cam = SyntheticD435(seed=args.seed)
    times: list[float] = []

    rows = {band: [] for band in BANDS_M}
    for _ in range(args.views):
        dist, pose = random_view(rng, t_world_hole)
        band = next(b for b in BANDS_M if b[0] <= dist <= b[1])
        res = measure(cam, scene, pose)
        rows[band].append(res)
        times.append(res["time_ms"])

    print(f"random views: {args.views} (seed {args.seed}); hole r = 20 mm, noise and artifacts on")
    print(
        "| distance m | views | in view | found: in view, rim clear | found: in view, patch on "
        "rim | found, not in view: n, max centre err mm | centre err mm med / p95 | axis err "
        "deg med / p95 |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for band, res in rows.items():
        vis = [r for r in res if r["visible"]]
        found_vis = [r for r in vis if r["found"]]
        hidden = [r["centre_mm"] for r in res if r["found"] and not r["visible"]]
        hidden_any = sum(1 for r in res if r["any"] and not r["visible"])
        c = [r["centre_mm"] for r in found_vis]
        a = [r["axis_deg"] for r in found_vis]
        print(
            f"| {band[0]:.1f}–{band[1]:.1f} | {len(res)} | {len(vis)} | "
            f"{_rate([r for r in vis if r['clear']])} | "
            f"{_rate([r for r in vis if not r['clear']])} | "
            f"{len(hidden)}, {max(hidden, default=0.0):.2f} ({hidden_any} at any quality) | "
            f"{_pct(c, 50)} / {_pct(c, 95)} | {_pct(a, 50)} / {_pct(a, 95)} |"
        )

    head_on_pose = camera_pose(t_world_hole, 0.6, (0.0, 0.0), (0.0, 0.0), 0.0)
    head_on = [measure(cam, scene, head_on_pose) for _ in range(50)]
    c = [r["centre_mm"] for r in head_on if r["found"]]
    a = [r["axis_deg"] for r in head_on if r["found"]]
    times += [r["time_ms"] for r in head_on]
    print(
        f"\n0.6 m head-on, 50 frames: found {len(c)}/50, centre error median {_pct(c, 50)} mm "
        f"(p95 {_pct(c, 95)}), axis error median {_pct(a, 50)} deg (p95 {_pct(a, 95)})"
    )

    blank = Scene(t_world_wall=scene.t_world_wall, holes=(), back_wall_m=scene.back_wall_m)
    n_blank = max(args.views // 2, 50)
    false_found = false_any = 0
    for _ in range(n_blank):
        _, pose = random_view(rng, t_world_hole)
        res = measure(cam, blank, pose)
        false_found += res["found"]
        false_any += res["any"]
        times.append(res["time_ms"])
    print(
        f"views of a wall without a hole: {n_blank}, found with quality >= {MIN_QUALITY}: "
        f"{false_found} (at any quality: {false_any})"
    )

    print(
        f"detection time per 848x480 frame: median {np.median(times):.1f} ms, p95 "
        f"{np.percentile(times, 95):.1f} ms, max {np.max(times):.1f} ms over {len(times)} frames"
    )


if __name__ == "__main__":
    main()
