"""The hole detector against the realistic synthetic D435: the artifact matrix (prints tables).

"Found" counts what the service would use: found with quality >= [vision] min_quality (0.5), in
views where the rim is fully in view (SyntheticFrame.hole_visible). A find more than 5 mm or 2°
off the truth is a *wrong* find (a confident bad pose), counted apart.

Matrix: artifact set × distance × tilt × radius. Each view: the camera on the hole's axis at the
distance, shifted up to 0.1 m sideways (the rim kept in view), tilted by the cell's tilt about a
random axis in the image plane and rolled ±20°; the detector is told the radius
([vision] expected_radius_m) and tolerance 0.3. The artifact sets (sim.d435.DepthArtifacts):

- ``realistic``: the defaults (what [vision.synthetic] gives): noise, stereo shadow and left band,
  flying pixels (10–50 % of a 2 px band), rim dropouts (up to a quarter), close-range speckle,
  invalid patches; a back wall 0.5 m behind;
- ``nothing_behind``, ``behind_5cm``, ``behind_2m``, ``behind_tilted`` (5 cm, 30°): the same
  with what lies behind the hole changed;
- ``flying_worst`` (50 % of a 3 px band, 50 mm beyond), ``dropout_worst`` (a quarter every frame).

Then hole-less views (flat and tilted walls, spheres, flying pixels, a hole of twice the expected
radius): any find is false. Then the time per 848x480 frame, full frame and tracked.

``--hostile N``: N more hole-less views made to look like holes: flat and ±25° walls at
0.25-1.5 m, each with invalid patches of the size looked for (radius f·(14-26 mm)/z, i.e.
20 mm ± 30 %; Poisson mean 6, more at close range as the camera gives them) whose borders keep
the default share of wrong disparities. Every find is listed with its range; the counts of
depth-edge tests run and passed tell what the test's level (1e-4) explains.

    python benchmarks/bench_vision.py            # the short run (about a minute)
    python benchmarks/bench_vision.py --full     # the whole matrix (long)
    python benchmarks/bench_vision.py --repeat 3 # each detection timed 3 times, the least kept
    python benchmarks/bench_vision.py --hostile 2000 --seed 1  # and the hostile hole-less set

``--repeat``: on a shared machine a detection is now and then slowed by the other processes (its
thread CPU time too: caches, the other hyperthread); detect_hole is deterministic, so the least of
a few runs of the same frame is its own cost. The tables are the same whatever the repeat.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import partial

import numpy as np

from fvs_rsi.config import VisionConfig
from fvs_rsi.pose import abc_to_matrix, angle_between_deg, invert
from fvs_rsi.vision import detector
from fvs_rsi.vision.detector import DetectorParams, HoleDetection, detect_hole
from sim.d435 import REALISTIC, DepthArtifacts, SyntheticD435
from sim.scene import BASE_DOWN, Hole, Scene, Sphere, single_hole_scene

MIN_QUALITY = VisionConfig().min_quality
WRONG_MM, WRONG_DEG = 5.0, 2.0
T_WORLD_HOLE = np.array(
    [[0.0, 0.0, 1.0, 2.4], [0.0, 1.0, 0.0, 0.0], [-1.0, 0.0, 0.0, 1.1], [0.0, 0.0, 0.0, 1.0]]
)  # [vision.synthetic] default: hole axis = base +X, its x axis = base −Z


@dataclass(frozen=True)
class ArtifactSet:
    artifacts: DepthArtifacts
    back_wall_m: float | None = 0.5
    back_tilt_deg: float = 0.0


SETS = {
    "realistic": ArtifactSet(REALISTIC),
    "nothing_behind": ArtifactSet(REALISTIC, None),
    "behind_5cm": ArtifactSet(REALISTIC, 0.05),
    "behind_2m": ArtifactSet(REALISTIC, 2.0),
    "behind_tilted": ArtifactSet(REALISTIC, 0.05, 30.0),
    "flying_worst": ArtifactSet(
        replace(REALISTIC, flying_pixel_share=(0.5, 0.5), flying_band_px=3, flying_beyond_m=0.05)
    ),
    "dropout_worst": ArtifactSet(replace(REALISTIC, rim_dropout_max=0.25)),
}
SHORT = {
    "sets": ("realistic", "nothing_behind", "behind_tilted"),
    "dist": (0.31, 0.45, 0.6, 0.9, 1.2),
    "tilt": (0.0, 20.0),
    "radius": (0.01, 0.02, 0.05),
    "frames": 4,
    "blank": 200,
}
FULL = {
    "sets": tuple(SETS),
    "dist": (0.31, 0.35, 0.4, 0.5, 0.6, 0.7, 0.9, 1.2, 1.5),
    "tilt": (0.0, 10.0, 20.0, 25.0),
    "radius": (0.01, 0.02, 0.03, 0.05),
    "frames": 10,
    "blank": 500,
}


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


def view(rng: np.random.Generator, dist_m: float, tilt_deg: float) -> np.ndarray:
    side = min(0.1, 0.15 * dist_m)
    rho, phi = side * math.sqrt(rng.uniform()), rng.uniform(0, 2 * math.pi)
    psi = rng.uniform(0, 2 * math.pi)
    tilt = (tilt_deg * math.cos(psi), tilt_deg * math.sin(psi))
    lateral = (rho * math.cos(phi), rho * math.sin(phi))
    return camera_pose(T_WORLD_HOLE, dist_m, lateral, tilt, rng.uniform(-20, 20))


REPEAT = 1  # --repeat: each detection timed this many times, the least kept


def timed(detect: Callable[[], HoleDetection]) -> tuple[HoleDetection, float, float]:
    """The detection and its least wall and thread CPU time (ms) over REPEAT runs."""
    wall_ms = cpu_ms = math.inf
    for _ in range(REPEAT):
        t0, c0 = time.perf_counter(), time.thread_time()
        det = detect()
        cpu_ms = min(cpu_ms, (time.thread_time() - c0) * 1e3)
        wall_ms = min(wall_ms, (time.perf_counter() - t0) * 1e3)
    return det, wall_ms, cpu_ms


def measure(
    cam: SyntheticD435, scene: Scene, t_world_cam: np.ndarray, params: DetectorParams
) -> dict:
    frame = cam.render(scene, t_world_cam)
    ref = invert(t_world_cam)[:3, :3] @ np.array(BASE_DOWN)
    det, wall_ms, cpu_ms = timed(
        lambda: detect_hole(
            frame.depth, frame.intrinsics, ref, depth_units_m=frame.depth_units_m, params=params
        )
    )
    out = {
        "time_ms": wall_ms,
        "cpu_ms": cpu_ms,
        "used": det.found and det.score >= MIN_QUALITY,
        "visible": frame.hole_visible,
        "reason": det.reason,
        "score": det.score,
    }
    if det.found and det.t_cam_hole is not None and frame.t_cam_hole is not None:
        truth = frame.t_cam_hole
        out["centre_mm"] = float(np.linalg.norm(det.t_cam_hole[:3, 3] - truth[:3, 3])) * 1e3
        # Signed error along camera x (image right, the stereo baseline's direction): where the
        # stereo shadow and the mixed band are not alike on both sides of the rim.
        out["x_mm"] = float(det.t_cam_hole[0, 3] - truth[0, 3]) * 1e3
        out["axis_deg"] = angle_between_deg(det.t_cam_hole[:3, 2], truth[:3, 2])
        out["wrong"] = out["used"] and (out["centre_mm"] > WRONG_MM or out["axis_deg"] > WRONG_DEG)
    return out


def _pct(values: list[float], q: float) -> str:
    return f"{np.percentile(values, q):.2f}" if values else "-"


def matrix(plan: dict, seed: int) -> tuple[list[float], list[float]]:
    rng = np.random.default_rng(seed)
    times: list[float] = []
    cpu: list[float] = []
    print(
        "| artifacts | distance m | tilt deg | radius mm | in view | found | wrong | "
        "centre mm med / p95 | axis deg med / p95 | CPU ms med | top miss reason |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    totals: dict[str, list[int]] = {}
    goal: dict[str, tuple[list[float], list[float]]] = {}  # 0.5-0.7 m: centre mm, axis deg
    x_bias: dict[tuple[str, float], list[float]] = {}  # signed camera-x error of the finds, mm
    for name in plan["sets"]:
        arts = SETS[name]
        cam = SyntheticD435(artifacts=arts.artifacts, seed=seed)
        for radius in plan["radius"]:
            scene = single_hole_scene(
                T_WORLD_HOLE,
                radius,
                back_wall_m=arts.back_wall_m,
                back_wall_tilt_deg=arts.back_tilt_deg,
            )
            params = DetectorParams(expected_radius_m=radius)
            for dist in plan["dist"]:
                for tilt in plan["tilt"]:
                    res = [
                        measure(cam, scene, view(rng, dist, tilt), params)
                        for _ in range(plan["frames"])
                    ]
                    times += [r["time_ms"] for r in res]
                    cpu += [r["cpu_ms"] for r in res]
                    vis = [r for r in res if r["visible"]]
                    found = [r for r in vis if r["used"] and not r["wrong"]]
                    wrong = sum(1 for r in res if r.get("wrong"))
                    misses = [r["reason"] or "low_quality" for r in vis if not r["used"]]
                    top = max(set(misses), key=misses.count) if misses else ""
                    ms = np.median([r["cpu_ms"] for r in res])
                    c = [r["centre_mm"] for r in found]
                    a = [r["axis_deg"] for r in found]
                    key = "target" if 0.3 <= dist <= 1.2 and tilt <= 20.0 else "beyond"
                    tot = totals.setdefault(f"{name} {key}", [0, 0, 0])
                    tot[0] += len(vis)
                    tot[1] += len(found)
                    tot[2] += wrong
                    x_bias.setdefault((name, dist), []).extend(r["x_mm"] for r in found)
                    if 0.5 <= dist <= 0.7:
                        g = goal.setdefault(name, ([], []))
                        g[0].extend(c)
                        g[1].extend(a)
                    print(
                        f"| {name} | {dist:.2f} | {tilt:.0f} | {radius * 1e3:.0f} | {len(vis)} | "
                        f"{len(found)} | {wrong} | {_pct(c, 50)} / {_pct(c, 95)} | "
                        f"{_pct(a, 50)} / {_pct(a, 95)} | {ms:.1f}"
                        f" | {top} |"
                    )
    print("\n| artifacts, range | in view | found | rate | wrong finds |")
    print("|---|---|---|---|---|")
    for key, (vis, found, wrong) in totals.items():
        rate = f"{100.0 * found / vis:.1f} %" if vis else "-"
        print(f"| {key} | {vis} | {found} | {rate} | {wrong} |")
    print("\n| artifacts, 0.5-0.7 m | finds | centre mm med / p95 | axis deg med / p95 |")
    print("|---|---|---|---|")
    for name, (c, a) in goal.items():
        print(
            f"| {name} | {len(c)} | {_pct(c, 50)} / {_pct(c, 95)} | {_pct(a, 50)} / {_pct(a, 95)} |"
        )
    dists = sorted({d for _, d in x_bias})
    print(
        "\n| artifacts: camera-x error median, mm | "
        + " | ".join(f"{d:.2f} m" for d in dists)
        + " |"
    )
    print("|---|" + "---|" * len(dists))
    for name in plan["sets"]:
        cells = (_pct(x_bias.get((name, d), []), 50) for d in dists)
        print(f"| {name} | " + " | ".join(cells) + " |")
    return times, cpu


def blanks(count: int, seed: int) -> tuple[int, list[float], list[float]]:
    """Views without the expected hole: flat and tilted walls, spheres, flying pixels at their
    edges, and a hole of twice the expected radius. Returns the false finds and the times."""
    rng = np.random.default_rng(seed + 1)
    cam = SyntheticD435(artifacts=REALISTIC, seed=seed + 1)
    params = DetectorParams(expected_radius_m=0.02)
    false = 0
    times: list[float] = []
    cpu: list[float] = []
    for i in range(count):
        kind = i % 4
        holes: tuple[Hole, ...] = ()
        clutter: tuple[Sphere, ...] = ()
        if kind == 2:
            holes = (Hole(0.0, 0.0, 0.04),)  # another hole, twice the radius looked for
        t_wall = T_WORLD_HOLE
        if kind == 1:
            t_wall = T_WORLD_HOLE @ np.block(
                [[abc_to_matrix(0.0, rng.uniform(-25, 25), rng.uniform(-25, 25)), np.zeros((3, 1))],
                 [np.zeros((1, 3)), np.ones((1, 1))]]
            )  # fmt: skip
        dist = rng.uniform(0.3, 1.2)
        pose = view(rng, dist, rng.uniform(0.0, 20.0))
        if kind == 3:
            # Spheres 2-5 cm across between the camera and the wall.
            for _ in range(3):
                along = rng.uniform(0.2, 0.8) * dist
                p = pose[:3, 3] + along * pose[:3, 2] + rng.uniform(-0.1, 0.1, 3) * along
                clutter += (Sphere(tuple(p), rng.uniform(0.01, 0.025)),)
        scene = Scene(t_world_wall=t_wall, holes=holes, clutter=clutter)
        res = measure(cam, scene, pose, params)
        false += res["used"]
        times.append(res["time_ms"])
        cpu.append(res["cpu_ms"])
    return false, times, cpu


HOSTILE_PATCHES = 6.0  # Poisson mean of hole-sized invalid patches a hostile view
HOSTILE_RADIUS_M = 0.02  # the hole looked for; its patches' radii within ± the tolerance
HOSTILE_RANGE_M = (0.25, 1.5)  # the wall's distance along the optical axis before the view's tilt


def hostile(count: int, seed: int) -> None:
    """Hole-less views whose only round things are invalid patches of the hole's size, with
    their borders' wrong disparities (in front and behind alike): every find is false. Prints
    each find, and the depth-edge tests run and passed (each passes by chance with probability
    below the test's level)."""
    rng = np.random.default_rng(seed + 3)
    cam = SyntheticD435(artifacts=REALISTIC, seed=seed + 3)
    params = DetectorParams(expected_radius_m=HOSTILE_RADIUS_M)
    r_lo_m, r_hi_m = (HOSTILE_RADIUS_M * (1.0 + k * params.radius_tolerance) for k in (-1, 1))
    # Depth-edge tests run, and passed at each level: the detector's own last. Under the
    # symmetric null (a blob's border outliers) a test passes at level a with probability <= a,
    # so the counts at the looser levels say whether the level explains what passes.
    alpha = detector._DEPTH_EDGE_ALPHA
    levels = (1e-2, 1e-3, alpha)
    runs = [0]
    passes = [0] * len(levels)
    real_test = detector._deeper_beyond_chance

    def counted(behind_w: np.ndarray) -> bool:
        runs[0] += 1
        try:
            for k, level in enumerate(levels):
                detector._DEPTH_EDGE_ALPHA = level
                passes[k] += real_test(behind_w)
        finally:
            detector._DEPTH_EDGE_ALPHA = alpha
        return real_test(behind_w)

    print("\n| hostile find | wall | range m | tilt deg | score | confident |")
    print("|---|---|---|---|---|---|")
    finds = confident = 0
    detector._deeper_beyond_chance = counted
    try:
        for i in range(count):
            tilted = i % 2 == 1
            t_wall = T_WORLD_HOLE
            if tilted:
                turn = abc_to_matrix(0.0, rng.uniform(-25, 25), rng.uniform(-25, 25))
                t_wall = T_WORLD_HOLE @ np.block(
                    [[turn, np.zeros((3, 1))], [np.zeros((1, 3)), np.ones((1, 1))]]
                )
            dist = rng.uniform(*HOSTILE_RANGE_M)
            tilt = rng.uniform(0.0, 20.0)
            f_px = cam.intrinsics.fx / dist
            cam.artifacts = replace(
                REALISTIC,
                invalid_patches_per_frame=HOSTILE_PATCHES,
                patch_radius_px=(f_px * r_lo_m, f_px * r_hi_m),
            )
            scene = Scene(t_world_wall=t_wall, holes=())
            res = measure(cam, scene, view(rng, dist, tilt), params)
            if res["reason"] is None:
                finds += 1
                confident += res["used"]
                print(
                    f"| {i} | {'tilted' if tilted else 'flat'} | {dist:.3f} | {tilt:.1f} | "
                    f"{res['score']:.2f} | {'yes' if res['used'] else 'no'} |"
                )
    finally:
        detector._deeper_beyond_chance = real_test
    print(
        f"\nhostile hole-less views: {count}, finds: {finds}, confident false finds "
        f"(quality >= {MIN_QUALITY}): {confident}; depth-edge tests run {runs[0]}, passed at "
        + ", ".join(
            f"{level:g}: {n} (chance at most {runs[0] * level:.2f})"
            for level, n in zip(levels, passes, strict=True)
        )
    )


def tracked(frames: int, seed: int) -> tuple[list[float], list[float], int]:
    """A camera approaching the hole from 0.9 to 0.5 m, 1 mm and 0.05° a frame (about what the
    servo does at 30 fps): each frame detected in full and tracked (told the previous pose).
    Returns both times and the frames the tracked search found."""
    rng = np.random.default_rng(seed + 2)
    cam = SyntheticD435(artifacts=REALISTIC, seed=seed + 2)
    scene = single_hole_scene(T_WORLD_HOLE, 0.02)
    params = DetectorParams()
    full_ms: list[float] = []
    track_ms: list[float] = []
    found = 0
    previous = None
    lateral = rng.uniform(-0.05, 0.05, 2)
    for i in range(frames):
        dist = 0.9 - 0.4 * i / max(1, frames - 1)
        pose = camera_pose(T_WORLD_HOLE, dist, tuple(lateral), (5.0 - 0.05 * i, 3.0), 0.0)
        frame = cam.render(scene, pose)
        ref = invert(pose)[:3, :3] @ np.array(BASE_DOWN)
        args = (frame.depth, frame.intrinsics, ref)
        det, _, cpu_ms = timed(partial(detect_hole, *args, params=params))
        full_ms.append(cpu_ms)
        if previous is not None:
            det_t, _, cpu_ms = timed(partial(detect_hole, *args, params=params, previous=previous))
            track_ms.append(cpu_ms)
            found += det_t.found and det_t.selection == "tracked"
            det = det_t if det_t.found else det
        previous = det.t_cam_hole if det.found and det.score >= MIN_QUALITY else None
    return full_ms, track_ms, found


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--full", action="store_true", help="the whole matrix (long)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument(
        "--repeat", type=int, default=1, help="time each detection N times, keep the least"
    )
    parser.add_argument(
        "--hostile", type=int, default=0, metavar="N", help="N hostile hole-less views too"
    )
    parser.add_argument(
        "--hostile-only", action="store_true", help="only the hostile set (with --hostile N)"
    )
    args = parser.parse_args()
    if args.repeat < 1:
        parser.error("--repeat must be at least 1")
    if args.hostile < 0 or (args.hostile_only and args.hostile == 0):
        parser.error("--hostile must be at least 0, and at least 1 with --hostile-only")
    global REPEAT
    REPEAT = args.repeat
    plan = FULL if args.full else SHORT
    t0 = time.perf_counter()
    if args.hostile:
        hostile(args.hostile, args.seed)
        if args.hostile_only:
            print(f"wall time {time.perf_counter() - t0:.0f} s")
            return
    times, cpu = matrix(plan, args.seed)
    false, blank_times, blank_cpu = blanks(plan["blank"], args.seed)
    print(f"\nhole-less views: {plan['blank']}, false finds (quality >= {MIN_QUALITY}): {false}")
    times += blank_times
    cpu += blank_cpu
    for name, t in (("wall clock", times), ("thread CPU time", cpu)):
        print(
            f"detection time per 848x480 frame ({name}), full frame: median {np.median(t):.1f} "
            f"ms, p99 {np.percentile(t, 99):.1f} ms, max {np.max(t):.1f} ms over {len(t)}"
        )
    full_ms, track_ms, n_tracked = tracked(120, args.seed)
    print(
        f"approach 0.9 -> 0.5 m, {len(full_ms)} frames (thread CPU time): full frame median "
        f"{np.median(full_ms):.1f}"
        f" ms, p99 {np.percentile(full_ms, 99):.1f} ms; tracked median {np.median(track_ms):.1f}"
        f" ms, p99 {np.percentile(track_ms, 99):.1f} ms (found in the region: {n_tracked}/"
        f"{len(track_ms)})"
    )
    print(f"wall time {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
