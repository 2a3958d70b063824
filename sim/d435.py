"""A synthetic RealSense D435: ray-cast depth images of a Scene with the camera's imperfections.

Camera frame: x right, y down, z forward (RealSense). Every pixel's ray is r = (xn, yn, 1), so a
ray parameter t *is* the z-depth the camera reports. The scene is cast analytically, vectorised
over whole rows and columns: the wall's front plane (its outline is, row by row, an interval of
columns cut by five half-planes), each hole only inside the image box of its rim (cylinder wall
or what lies behind), the back wall, spheres. Then, as a D435 gives it:

- stereo occlusion: the right imager sits B = 50 mm to the right (+x) of the left imager, whose
  view the depth image is. A point the right imager cannot see has no depth: the band at the
  image's left edge (u − f·B/z < 0) and the shadow left of every foreground edge, e.g. inside a
  hole's right rim, of width f·B·(1/z_front − 1/z_back) px;
- noise: σ_z = z²·σ_d/(f·B) with subpixel matching noise σ_d ≈ 0.08 px (0.94 mm at 0.5 m, 3.8 mm
  at 1 m), Gaussian (drawn from a per-camera bank of normals at a random offset and sign per
  frame: drawing 400 k normals costs 4 ms, a slice nothing);
- flying (mixed) pixels: in a band of ``flying_band_px`` on both sides of every depth edge
  inside a hole's or a sphere's image box (also where depth meets no depth), a share of the band
  drawn per frame from ``flying_pixel_share`` takes a depth anywhere between the two surfaces or
  up to ``flying_beyond_m`` beyond either (the stereo window straddles the edge); where the far
  side has no depth, the mixed depth lies up to ``flying_beyond_m`` behind the near one;
- rim dropouts: per frame and hole, an arc of up to ``rim_dropout_max`` of the rim (dark,
  chamfered or shiny edge; half the time centred on the rim's left side, where the IR
  projector's shadow falls) has no depth in a band of a few pixels around it;
- ``mixed_across_shadow`` (on by default): the mixed pixels beside the stereo shadow span the
  wall to the surface the shadow falls on, as at any other depth edge;
- invalid patches (low texture, a specular spot): ragged blobs of no depth, on whose border
  ``patch_edge_outlier_share`` of the pixels that keep a depth keep it with a wrong disparity
  (±0.5-3 px: at 1 m, d = f·B/z ≈ 21 px, centimetres in front or behind alike);
- close range (below ``close_range_m``, worst from 0.3 m down to MinZ): speckle, i.e. up to
  ``close_speckle_max`` of the pixels drop out and the matching noise doubles, and more invalid
  patches;
- range MinZ–3 m (outside -> 0), MinZ = f·B/126 px (0.17 m at 848x480: the nearest depth whose
  disparity the D4 matcher's 126 px search reaches), and Z16 quantisation at 1 mm units.

Deterministic for a given seed and sequence of calls. Every frame carries its ground truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from fvs_rsi.config import SyntheticVisionConfig
from fvs_rsi.pose import invert
from fvs_rsi.vision.intrinsics import D435_848X480, Intrinsics
from sim.scene import Hole, Scene, Sphere

BASELINE_M = 0.05  # D435 stereo baseline
# The D4 ASIC's disparity search range at its default disparity shift (0): a point nearer than
# f·B/126 has a disparity the matcher never tries, and gets no depth (MinZ).
DISPARITY_SEARCH_PX = 126
# Speckle is at its worst from here down to MinZ: the reference's "usable from about 0.2-0.3 m";
# nearer than 0.3 m the projector's pattern saturates the imagers further, not less.
_CLOSE_WORST_M = 0.3
_RIM_SAMPLES = 64  # points on a rim circle used to bound its image box and judge visibility
_PAD_PX = 3
_VISIBLE_MARGIN_PX = 4.0
_EDGE_JUMP_M = 0.01  # a neighbour pair farther apart than this in depth is a depth edge
_MAX_VIEW_EDGE_ANGLE = 1e-6  # rays closer than this to parallel with the wall plane miss it


@dataclass(frozen=True, slots=True)
class DepthArtifacts:
    """What makes a D435 image imperfect (see the module header). ``IDEAL`` switches all off,
    ``REALISTIC`` switches the realistic set on.

    The defaults are what a D435 shows (issue #11): noise, invalid patches, the stereo shadow,
    and flying pixels in 10-50 % of the edge band (beside the shadow as at any other edge), rim
    dropouts of up to a quarter of the rim, speckle of up to 15 % at 0.3 m and nearer.
    ``REALISTIC`` is the defaults, by name."""

    subpixel_rms_px: float = 0.08  # σ_d of stereo matching
    flying_pixel_share: tuple[float, float] = (0.1, 0.5)  # of the edge band, drawn per frame
    flying_band_px: int = 2  # band half-width on each side of a depth edge
    flying_beyond_m: float = 0.03  # how far beyond either surface a mixed depth may lie
    rim_dropout_max: float = 0.25  # share of the rim an arc of no depth may take, per frame
    invalid_patches_per_frame: float = 1.0  # Poisson mean of invalid blobs
    patch_radius_px: tuple[float, float] = (4.0, 14.0)
    stereo_occlusion: bool = True  # the left band and the shadows beside foreground edges
    close_range_m: float = 0.45  # below this depth speckle and invalid patches grow
    close_speckle_max: float = 0.15  # share of pixels dropped at 0.3 m and nearer
    # An invalid patch's border as a D435 gives it: the matcher's confidence fails gradually
    # there, and of the border pixels that keep a depth (the ragged ±1.5 px band, about half
    # kept: 1-2 px wide) this share keeps one with a disparity error of ±(0.5-3) px, in front
    # and behind alike. A quarter: a low-texture blob's border is where the matcher's
    # second-peak test is marginal, and of the pixels it passes there a sizeable minority, not
    # most, match the wrong window (we have no measured figure; 0 switches the outliers off).
    patch_edge_outlier_share: float = 0.25
    # Mixed pixels beside the stereo shadow (inside a hole's image-right rim): the reference
    # (kr120_d435.md) has them "between the two surfaces, or beyond them", the wall and the
    # surface behind, which the left imager sees there though the right one does not. Off, the
    # shadow is a strip without depth several px wide (f·B·(1/z_wall − 1/z_behind): 18 px at
    # 0.55 m, 6 px at 1.1 m) and the edge band, 2 px, sees only the wall across it: the mixed
    # pixels at the image-right rim take the wall's depth −30 to +60 mm, those at the left rim
    # the wall's to the surface behind. Neither side of a real rim knows which imager it is on:
    # that one-sidedness is most of the detector's camera-x bias (docs/vision.md, sixth wave).
    # On by default: a camera kinder than a real one hides what a user will meet.
    mixed_across_shadow: bool = True

    def __post_init__(self) -> None:
        lo, hi = self.flying_pixel_share
        if not 0.0 <= lo <= hi <= 1.0:
            raise ValueError("flying_pixel_share must be 0 <= low <= high <= 1")
        if self.flying_band_px < 1 or self.flying_beyond_m < 0.0:
            raise ValueError("flying_band_px must be >= 1 and flying_beyond_m >= 0")
        if not 0.0 <= self.subpixel_rms_px <= 1.0:
            raise ValueError("subpixel_rms_px must be in [0, 1] px")
        if not 0.0 <= self.rim_dropout_max <= 1.0 or not 0.0 <= self.close_speckle_max <= 1.0:
            raise ValueError("rim_dropout_max and close_speckle_max must be in [0, 1]")
        if not 0.0 <= self.patch_edge_outlier_share <= 1.0:
            raise ValueError("patch_edge_outlier_share must be in [0, 1]")

    @property
    def flying(self) -> bool:
        return self.flying_pixel_share[1] > 0.0


IDEAL = DepthArtifacts(
    subpixel_rms_px=0.0,
    flying_pixel_share=(0.0, 0.0),
    rim_dropout_max=0.0,
    invalid_patches_per_frame=0.0,
    stereo_occlusion=False,
    close_speckle_max=0.0,
)


# What a D435 shows (the ranges): mixed pixels in 10-50 % of the edge band, rim dropouts
# of up to a quarter of the rim, speckle of up to 15 % at 0.3 m and nearer: the defaults.
REALISTIC = DepthArtifacts()


def artifacts_from_config(syn: SyntheticVisionConfig) -> DepthArtifacts:
    """The ``[vision.synthetic]`` artifact knobs (``noise = false``: an ideal camera)."""
    if not syn.noise:
        return IDEAL
    return DepthArtifacts(
        flying_pixel_share=syn.flying_pixel_share,
        flying_band_px=syn.flying_band_px,
        flying_beyond_m=syn.flying_beyond_m,
        rim_dropout_max=syn.rim_dropout_max,
        invalid_patches_per_frame=syn.invalid_patches_per_frame,
        close_speckle_max=syn.close_speckle_max,
        subpixel_rms_px=syn.subpixel_rms_px,
        stereo_occlusion=syn.stereo_occlusion,
        mixed_across_shadow=syn.mixed_across_shadow,
        patch_edge_outlier_share=syn.patch_edge_outlier_share,
    )


@dataclass(frozen=True, slots=True)
class SyntheticFrame:
    depth: np.ndarray  # (height, width) uint16, Z16
    depth_units_m: float
    intrinsics: Intrinsics
    frame_number: int
    t_cam_holes: tuple[np.ndarray, ...]  # the true hole frames in the camera frame, scene order
    # Hole 0's whole rim, with a ring of _VISIBLE_MARGIN_PX around it, is in the image, in range
    # and seen by both imagers: a detector can be expected to find it.
    hole_visible: bool
    # ... and no invalid patch reaches into the image box of that rim.
    rim_clear: bool

    @property
    def t_cam_hole(self) -> np.ndarray | None:
        """The true pose of hole 0 (the one the scene is about), or None if it has no holes."""
        return self.t_cam_holes[0] if self.t_cam_holes else None


class SyntheticD435:
    def __init__(
        self,
        intrinsics: Intrinsics = D435_848X480,
        artifacts: DepthArtifacts = DepthArtifacts(),
        seed: int = 0,
        min_range_m: float | None = None,
        max_range_m: float = 3.0,
        depth_units_m: float = 0.001,
        baseline_m: float = BASELINE_M,
        disparity_search_px: int = DISPARITY_SEARCH_PX,
    ) -> None:
        """``min_range_m``: the nearest depth reported; None is the D435's MinZ, f·B over the
        ``disparity_search_px`` (0.169 m at 848x480, f = 425 px, B = 50 mm)."""
        if not baseline_m > 0.0 or not disparity_search_px >= 1:
            raise ValueError("need baseline_m > 0 and disparity_search_px >= 1")
        if min_range_m is None:
            min_range_m = intrinsics.fx * baseline_m / disparity_search_px
        if not 0.0 < min_range_m < max_range_m:
            raise ValueError("need 0 < min_range_m < max_range_m")
        if not depth_units_m > 0.0 or max_range_m / depth_units_m > 65535:
            raise ValueError("depth units must be > 0 and max range fit in 16 bits")
        self.intrinsics = intrinsics
        self.artifacts = artifacts
        self.min_range_m = min_range_m
        self.max_range_m = max_range_m
        self.depth_units_m = depth_units_m
        self.baseline_m = baseline_m
        self.frame_number = 0
        self._rng = np.random.default_rng(seed)
        # The patch-border outliers draw from their own stream: with them on, a frame is the
        # frame with them off plus the outliers, pixel for pixel everywhere else.
        self._outlier_rng = np.random.default_rng((seed, 1))
        self._xn, self._yn = intrinsics.ray_coordinates(np.float32)
        self._cols = np.arange(intrinsics.width, dtype=np.float32)
        n = intrinsics.width * intrinsics.height
        self._noise_bank = (
            self._rng.standard_normal(3 * n, dtype=np.float32)
            if artifacts.subpixel_rms_px > 0.0
            else None
        )

    # -- public ---------------------------------------------------------------------------------
    def render(self, scene: Scene, t_world_cam: np.ndarray) -> SyntheticFrame:
        """One Z16 frame of ``scene`` seen from the camera pose ``t_world_cam`` (metres)."""
        t_cam_world = invert(np.asarray(t_world_cam, dtype=float))
        depth = self.render_metres(scene, t_cam_world)
        closeness = self._closeness(depth)
        self._apply_noise(depth, closeness)
        patches = self._apply_invalid_patches(depth, closeness)
        self._apply_speckle(depth, closeness)
        z16 = self._quantise(depth)
        truth = tuple(t_cam_world @ scene.t_world_hole(i) for i in range(len(scene.holes)))
        visible = bool(scene.holes) and self._rim_visible(scene, t_cam_world, 0)
        clear = visible
        if visible and patches:
            geo = _WallGeometry(t_cam_world @ scene.t_world_wall, self.baseline_m)
            box = self._hole_box(scene, geo, 0)
            clear = box is None or not any(
                box[1].start <= u1 and u0 < box[1].stop and box[0].start <= v1 and v0 < box[0].stop
                for v0, v1, u0, u1 in patches
            )
        frame = SyntheticFrame(
            z16, self.depth_units_m, self.intrinsics, self.frame_number, truth, visible, clear
        )
        self.frame_number += 1
        return frame

    def render_metres(self, scene: Scene, t_cam_world: np.ndarray) -> np.ndarray:
        """Float32 depth in metres (0 = no surface or not seen by both imagers), before noise."""
        h, w = self.intrinsics.height, self.intrinsics.width
        depth = np.zeros((h, w), dtype=np.float32)
        geo = _WallGeometry(t_cam_world @ scene.t_world_wall, self.baseline_m)
        if geo.dn <= 0.0:
            # The camera is at or behind the wall's front plane: nothing of this scene faces it.
            return depth
        nd = (geo.n[0] * self._xn)[None, :] + (geo.n[1] * self._yn + geo.n[2])[:, None]
        lo, hi = self._wall_columns(scene, geo)
        on_wall = (self._cols[None, :] >= lo[:, None]) & (self._cols[None, :] <= hi[:, None])
        np.divide(np.float32(geo.dn), nd, out=depth, where=on_wall)
        if scene.back_wall_m is not None:
            # The back plane m·p = h in the camera frame (m its normal, tilted about wall x).
            m, h_m = geo.back_plane(scene)
            nb = (m[0] * self._xn)[None, :] + (m[1] * self._yn + m[2])[:, None]
            beyond = ~on_wall & (nb > _MAX_VIEW_EDGE_ANGLE)
            np.divide(np.float32(h_m), nb, out=depth, where=beyond)
        edge_boxes = []
        hole_boxes = []
        # The depth of what the stereo shadow hides from the right imager (0 elsewhere).
        across = self.artifacts.flying and self.artifacts.mixed_across_shadow
        hidden = np.zeros_like(depth) if across else None
        for index in range(len(scene.holes)):
            box = self._hole_box(scene, geo, index)
            if box is not None:
                self._cast_hole(scene, geo, index, box, depth, hidden)
                edge_boxes.append(box)
                hole_boxes.append((index, box))
        for sphere in scene.clutter:
            box = self._cast_sphere(sphere, t_cam_world, depth)
            if box is not None:
                edge_boxes.append(box)
        if self.artifacts.stereo_occlusion:
            self._occlude_wall_shadow(scene, geo, lo, hi, depth)
            self._occlude_left_band(depth)
        if self.artifacts.flying:
            share = float(self._rng.uniform(*self.artifacts.flying_pixel_share))
            for box in edge_boxes:
                self._fly_pixels(depth[box], share, None if hidden is None else hidden[box])
        if self.artifacts.rim_dropout_max > 0.0:
            for index, box in hole_boxes:
                self._drop_rim_arc(scene, geo, index, box, depth)
        return depth

    # -- the scene ------------------------------------------------------------------------------
    def _wall_columns(self, scene: Scene, geo: _WallGeometry) -> tuple[np.ndarray, np.ndarray]:
        """Per row, the first and last column (float, inclusive) whose ray hits the wall's front.

        For a ray with n·r > 0 the hit's wall coordinate is a = (g·r)/(n·r), so |a| <= w/2 is two
        half-planes (g ± w/2·n)·r >= 0, linear in (xn, yn); likewise for b; n·r > 0 is a fifth.
        """
        half_w, half_h = scene.width_m / 2.0, scene.height_m / 2.0
        planes = [
            geo.n - np.array([0.0, 0.0, _MAX_VIEW_EDGE_ANGLE]),
            geo.g1 + half_w * geo.n,
            half_w * geo.n - geo.g1,
            geo.g2 + half_h * geo.n,
            half_h * geo.n - geo.g2,
        ]
        fx, ppx = self.intrinsics.fx, self.intrinsics.ppx
        yn = self._yn.astype(np.float64)
        lo = np.full(yn.shape, -np.inf)
        hi = np.full(yn.shape, np.inf)
        for alpha, beta, gamma in planes:
            # alpha·xn + beta·yn + gamma >= 0  <=>  xn >= or <= -(beta·yn + gamma)/alpha
            rest = beta * yn + gamma
            if abs(alpha) < 1e-12:
                lo[rest < 0.0] = np.inf  # no column of this row qualifies
                continue
            bound_u = -rest / alpha * fx + ppx
            if alpha > 0.0:
                lo = np.maximum(lo, bound_u)
            else:
                hi = np.minimum(hi, bound_u)
        return lo.astype(np.float32), hi.astype(np.float32)

    def _hole_box(self, scene: Scene, geo: _WallGeometry, index: int) -> tuple[slice, slice] | None:
        hole = scene.holes[index]
        rim = _circle(hole, 0.0)
        if scene.thickness_m > 0.0:
            rim = np.vstack((rim, _circle(hole, scene.thickness_m)))
        pts = rim @ geo.r.T + geo.o
        h, w = self.intrinsics.height, self.intrinsics.width
        if np.any(pts[:, 2] <= 1e-3):
            return (slice(0, h), slice(0, w))
        uv = self.intrinsics.project(pts)
        # The image of a convex rim lies inside the box of its sampled points up to the sag
        # between samples (< 0.5 % of the radius for 64 samples), covered by the padding.
        u0 = max(0, math.floor(uv[:, 0].min()) - _PAD_PX)
        u1 = min(w, math.ceil(uv[:, 0].max()) + _PAD_PX + 1)
        v0 = max(0, math.floor(uv[:, 1].min()) - _PAD_PX)
        v1 = min(h, math.ceil(uv[:, 1].max()) + _PAD_PX + 1)
        if u0 >= u1 or v0 >= v1:
            return None
        return (slice(v0, v1), slice(u0, u1))

    def _cast_hole(
        self,
        scene: Scene,
        geo: _WallGeometry,
        index: int,
        box: tuple[slice, slice],
        depth: np.ndarray,
        hidden: np.ndarray | None = None,
    ) -> None:
        """Rays through hole ``index``'s front disc hit its cylinder wall or what lies behind;
        the depth of what the right imager cannot see goes to ``hidden`` (when given)."""
        hole = scene.holes[index]
        xn, yn, nd, a, b = self._wall_hits(geo, box)
        in_disc = (a - hole.x_m) ** 2 + (b - hole.y_m) ** 2 < hole.radius_m**2
        # Where the disc sticks out of the wall's outline the back wall is already there.
        on_wall = (np.abs(a) <= scene.width_m / 2.0) & (np.abs(b) <= scene.height_m / 2.0)
        through = (nd > _MAX_VIEW_EDGE_ANGLE) & in_disc & on_wall
        sub = depth[box]
        if not np.any(through):
            return
        vv, uu = np.nonzero(through)
        # Rays in wall coordinates: origin c (the camera centre), direction d per pixel (d·n = nd).
        rays = np.column_stack((xn[0, uu], yn[vv, 0], np.ones(vv.size)))
        d = rays @ geo.r
        c = geo.cam_in_wall
        ex, ey = c[0] - hole.x_m, c[1] - hole.y_m
        qa = d[:, 0] ** 2 + d[:, 1] ** 2
        qb = 2.0 * (d[:, 0] * ex + d[:, 1] * ey)
        qc = ex * ex + ey * ey - hole.radius_m**2
        with np.errstate(divide="ignore", invalid="ignore"):
            t_exit = (-qb + np.sqrt(np.maximum(qb * qb - 4.0 * qa * qc, 0.0))) / (2.0 * qa)
        z_exit = c[2] + t_exit * d[:, 2]
        hit_cylinder = (qa > 1e-12) & (z_exit < scene.thickness_m)
        t_hit = np.where(hit_cylinder, t_exit, np.nan)
        if scene.back_wall_m is not None:
            # The back plane n_b·p = h_b in wall coordinates (tilted about the wall's x axis).
            n_b, h_b = _back_plane_in_wall(scene)
            with np.errstate(divide="ignore", invalid="ignore"):
                t_back = (h_b - float(n_b @ c)) / (d @ n_b)
            t_back = np.where(t_back > 0.0, t_back, np.nan)
            t_hit = np.where(hit_cylinder, t_hit, t_back)
        t_hit = np.nan_to_num(t_hit, nan=0.0)
        if self.artifacts.stereo_occlusion:
            points_w = c + t_hit[:, None] * d
            shadowed = ~self._right_imager_sees(scene, geo, points_w) & (t_hit > 0.0)
            if hidden is not None:
                hidden[box][vv[shadowed], uu[shadowed]] = t_hit[shadowed]
            t_hit[shadowed] = 0.0
        sub[vv, uu] = t_hit.astype(np.float32)

    def _wall_hits(
        self, geo: _WallGeometry, box: tuple[slice, slice]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Per pixel of ``box``: its ray (xn, yn), n·r, and the wall coordinates (a, b) where the
        ray meets the wall's front plane."""
        xn = self._xn[box[1]].astype(np.float64)[None, :]
        yn = self._yn[box[0]].astype(np.float64)[:, None]
        nd = geo.n[0] * xn + geo.n[1] * yn + geo.n[2]
        with np.errstate(divide="ignore", invalid="ignore"):
            a = (geo.g1[0] * xn + geo.g1[1] * yn + geo.g1[2]) / nd
            b = (geo.g2[0] * xn + geo.g2[1] * yn + geo.g2[2]) / nd
        return xn, yn, nd, a, b

    def _cast_sphere(
        self, sphere: Sphere, t_cam_world: np.ndarray, depth: np.ndarray
    ) -> tuple[slice, slice] | None:
        centre = t_cam_world[:3, :3] @ np.asarray(sphere.centre_m) + t_cam_world[:3, 3]
        rho = sphere.radius_m
        if centre[2] - rho <= 1e-3:
            return None  # reaching behind the camera: not a case this scene needs
        corners = centre + rho * np.array(
            [[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float
        )
        uv = self.intrinsics.project(corners)
        h, w = depth.shape
        u0, u1 = max(0, math.floor(uv[:, 0].min())), min(w, math.ceil(uv[:, 0].max()) + 1)
        v0, v1 = max(0, math.floor(uv[:, 1].min())), min(h, math.ceil(uv[:, 1].max()) + 1)
        if u0 >= u1 or v0 >= v1:
            return None
        xn = self._xn[u0:u1].astype(np.float64)[None, :]
        yn = self._yn[v0:v1].astype(np.float64)[:, None]
        rr = xn * xn + yn * yn + 1.0
        rc = xn * centre[0] + yn * centre[1] + centre[2]
        disc = rc * rc - rr * (centre @ centre - rho * rho)
        with np.errstate(invalid="ignore"):
            t = (rc - np.sqrt(disc)) / rr
        sub = depth[v0:v1, u0:u1]
        hit = (disc >= 0.0) & (t > 0.0) & ((sub == 0.0) | (t < sub))
        sub[hit] = t[hit]
        return (slice(v0, v1), slice(u0, u1))

    # -- what the right imager sees -------------------------------------------------------------
    def _right_imager_sees(
        self, scene: Scene, geo: _WallGeometry, points_w: np.ndarray
    ) -> np.ndarray:
        """Whether the segment from each wall-frame point to the right imager clears the wall.

        A point behind the front face is seen iff the segment crosses the front face (z = 0) and,
        if it starts behind the back face, the back face (z = thickness) outside the wall's
        material; the hole cylinders are convex, so two crossings decide it exactly.
        """
        right = geo.right_in_wall
        seen = np.ones(len(points_w), dtype=bool)
        for plane_z in (0.0, scene.thickness_m):
            behind = points_w[:, 2] > plane_z + 1e-9
            dz = right[2] - points_w[:, 2]
            with np.errstate(divide="ignore", invalid="ignore"):
                s = (plane_z - points_w[:, 2]) / dz
                q = points_w + s[:, None] * (right - points_w)
            seen &= ~(behind & _on_material(scene, q[:, 0], q[:, 1]))
        return seen

    def _occlude_wall_shadow(
        self, scene: Scene, geo: _WallGeometry, lo: np.ndarray, hi: np.ndarray, depth: np.ndarray
    ) -> None:
        """Back-wall pixels just left of the wall's outline that the right imager cannot see."""
        if scene.back_wall_m is None:
            return
        fx = self.intrinsics.fx
        # The widest shadow, f·B·(1/z_front − 1/z_back) < f·B/z_front: nothing nearer than the
        # minimum range has depth, so the D435's shadow is at most its disparity search wide.
        width_px = math.ceil(fx * self.baseline_m / self.min_range_m) + 1
        w = depth.shape[1]
        rows = np.nonzero((lo <= hi) & (lo > 0.0) & (lo < w))[0]
        if rows.size == 0:
            return
        first_wall = np.ceil(lo[rows]).astype(int)
        start = np.maximum(first_wall - width_px, 0)
        uu = start[:, None] + np.arange(width_px)[None, :]
        vv = np.broadcast_to(rows[:, None], uu.shape)
        keep = uu < first_wall[:, None]
        uu, vv = uu[keep], vv[keep]
        z = depth[vv, uu].astype(np.float64)
        valid = z > 0.0
        uu, vv, z = uu[valid], vv[valid], z[valid]
        points_cam = np.column_stack((self._xn[uu] * z, self._yn[vv] * z, z))
        points_w = (points_cam - geo.o) @ geo.r
        hidden = ~self._right_imager_sees(scene, geo, points_w)
        depth[vv[hidden], uu[hidden]] = 0.0

    def _occlude_left_band(self, depth: np.ndarray) -> None:
        """Pixels whose point falls left of the right imager's image (u − f·B/z < −0.5)."""
        # The band is f·B/z wide (Intel's "invalid depth band"), so at most f·B/min_range: the
        # disparity search range (126 px) at MinZ, where the nearest reported depth lies.
        fb = self.intrinsics.fx * self.baseline_m
        cols = min(depth.shape[1], math.ceil(fb / self.min_range_m) + 1)
        band = depth[:, :cols]
        with np.errstate(divide="ignore"):
            hidden = self._cols[None, :cols] - fb / band < -0.5
        band[hidden & (band > 0.0)] = 0.0

    def _rim_visible(self, scene: Scene, t_cam_world: np.ndarray, index: int) -> bool:
        geo = _WallGeometry(t_cam_world @ scene.t_world_wall, self.baseline_m)
        pts = _circle(scene.holes[index], 0.0) @ geo.r.T + geo.o
        z = pts[:, 2]
        if geo.dn <= 0.0 or np.any(z < self.min_range_m) or np.any(z > self.max_range_m):
            return False
        uv = self.intrinsics.project(pts)
        w, h = self.intrinsics.width, self.intrinsics.height
        inside = (
            (uv[:, 0] >= 1.0) & (uv[:, 0] <= w - 2.0) & (uv[:, 1] >= 1.0) & (uv[:, 1] <= h - 2.0)
        )
        seen_right = uv[:, 0] - self.intrinsics.fx * self.baseline_m / z >= 1.0
        return bool(np.all(inside & seen_right))

    # -- the camera's imperfections ---------------------------------------------------------------
    def _fly_pixels(self, box: np.ndarray, share: float, hidden: np.ndarray | None = None) -> None:
        """Mixed pixels: a ``share`` of the pixels within ``flying_band_px`` of a depth edge (a
        jump between surfaces, or depth next to no depth) take a depth between the two sides or
        up to ``flying_beyond_m`` beyond them. ``hidden``: the depth the stereo shadow hides
        (mixed_across_shadow): the far side of an edge is then what the left imager sees."""
        size = 2 * self.artifacts.flying_band_px + 1
        beyond = self.artifacts.flying_beyond_m
        valid = box > 0.0
        near = ndimage.minimum_filter(np.where(valid, box, np.inf), size=size)
        far = ndimage.maximum_filter(box if hidden is None else np.maximum(box, hidden), size=size)
        next_to_nothing = ndimage.minimum_filter(box, size=size) == 0.0
        has_near = np.isfinite(near)
        jump = has_near & (far - np.where(has_near, near, 0.0) > _EDGE_JUMP_M)
        band = has_near & (jump | next_to_nothing)
        pick = band & (self._rng.random(box.shape, dtype=np.float32) < share)
        lo = near[pick]
        hi = np.where(jump[pick], far[pick], lo + beyond)
        mixed = self._rng.uniform(lo - beyond, hi + beyond).astype(np.float32)
        box[pick] = np.maximum(mixed, np.float32(0.01))

    def _drop_rim_arc(
        self,
        scene: Scene,
        geo: _WallGeometry,
        index: int,
        box: tuple[slice, slice],
        depth: np.ndarray,
    ) -> None:
        """No depth on an arc of the rim, from 1 px inside it to 3 px outside: up to
        ``rim_dropout_max`` of the circle, half the time centred on its image-left side (the IR
        projector's shadow beside an edge), else anywhere."""
        share = float(self._rng.uniform(0.0, self.artifacts.rim_dropout_max))
        if share <= 0.0:
            return
        hole = scene.holes[index]
        left = geo.r.T @ np.array([-1.0, 0.0, 0.0])  # image-left, in wall coordinates
        if self._rng.random() < 0.5:
            centre = math.atan2(left[1], left[0])
        else:
            centre = float(self._rng.uniform(-np.pi, np.pi))
        _, _, nd, a, b = self._wall_hits(geo, box)
        with np.errstate(divide="ignore", invalid="ignore"):
            px_m = geo.dn / nd / self.intrinsics.fx  # one pixel's footprint on the wall
        rho = np.hypot(a - hole.x_m, b - hole.y_m)
        ring = (nd > _MAX_VIEW_EDGE_ANGLE) & (rho > hole.radius_m - px_m)
        ring &= rho < hole.radius_m + 3.0 * px_m
        off = np.angle(np.exp(1j * (np.arctan2(b - hole.y_m, a - hole.x_m) - centre)))
        depth[box][ring & (np.abs(off) < share * np.pi)] = 0.0

    def _closeness(self, depth: np.ndarray) -> np.ndarray | None:
        """Per pixel, 0 at ``close_range_m`` and beyond, rising to 1 at 0.3 m (or the minimum
        range, if farther) and 1 nearer; None when nothing is that close (or close-range effects
        are off)."""
        arts = self.artifacts
        worst_m = max(_CLOSE_WORST_M, self.min_range_m)
        if arts.close_speckle_max <= 0.0 or arts.close_range_m <= worst_m:
            return None
        valid = depth > 0.0
        if not np.any(valid & (depth < arts.close_range_m)):
            return None
        span = arts.close_range_m - worst_m
        c = np.clip((arts.close_range_m - depth) / np.float32(span), 0.0, 1.0)
        c[~valid] = 0.0
        return c

    def _apply_noise(self, depth: np.ndarray, closeness: np.ndarray | None) -> None:
        if self._noise_bank is None:
            return
        n = depth.size
        offset = int(self._rng.integers(0, self._noise_bank.size - n + 1))
        sign = 1.0 if self._rng.random() < 0.5 else -1.0
        # σ_z = z²·σ_d/(f·B): z + z²·k·N(0,1) with k = ±σ_d/(f·B); 0 (no depth) stays 0.
        k = np.float32(
            sign * self.artifacts.subpixel_rms_px / (self.intrinsics.fx * self.baseline_m)
        )
        normals: np.ndarray = self._noise_bank[offset : offset + n].reshape(depth.shape)
        if closeness is not None:
            # Close range: the projector's pattern saturates and matching degrades (up to 2×).
            normals = normals * (1.0 + closeness)
        depth += depth * depth * (k * normals)

    def _apply_speckle(self, depth: np.ndarray, closeness: np.ndarray | None) -> None:
        """Close-range speckle: 2x2 clumps of no depth, up to ``close_speckle_max`` of them."""
        if closeness is None:
            return
        h, w = depth.shape
        c = closeness[::2, ::2]
        drop = self._rng.random(c.shape, dtype=np.float32) < self.artifacts.close_speckle_max * c
        full = np.repeat(np.repeat(drop, 2, axis=0), 2, axis=1)[:h, :w]
        depth[full] = 0.0

    def _apply_invalid_patches(
        self, depth: np.ndarray, closeness: np.ndarray | None
    ) -> list[tuple[int, int, int, int]]:
        """Irregular blobs of no depth (what low texture or a specular spot gives): star-shaped
        around a centre, radius r0·(1 + Σ a_k·cos(k·θ + φ_k)) for k = 2..4, a_k up to 0.3, with
        a ragged outline as a D435 gives it (stereo matching fails pixel by pixel there).
        Returns the image box (v0, v1, u0, u1) of each."""
        lam = self.artifacts.invalid_patches_per_frame
        if closeness is not None:
            lam *= 1.0 + 4.0 * float(np.mean(closeness))  # up to 5x at 0.3 m and nearer
        boxes: list[tuple[int, int, int, int]] = []
        if lam <= 0.0:
            return boxes
        h, w = depth.shape
        r_lo, r_hi = self.artifacts.patch_radius_px
        for _ in range(int(self._rng.poisson(lam))):
            cu, cv = self._rng.uniform(0, w), self._rng.uniform(0, h)
            r0 = self._rng.uniform(r_lo, r_hi)
            amp = self._rng.uniform(0.0, 0.3, 3)
            phase = self._rng.uniform(0.0, 2.0 * np.pi, 3)
            reach = r0 * (1.0 + amp.sum())
            u0, u1 = max(0, int(cu - reach)), min(w, int(cu + reach) + 1)
            v0, v1 = max(0, int(cv - reach)), min(h, int(cv + reach) + 1)
            if u0 >= u1 or v0 >= v1:
                continue
            du = np.arange(u0, u1)[None, :] - cu
            dv = np.arange(v0, v1)[:, None] - cv
            theta = np.arctan2(dv, du)
            radius = r0 * (
                1.0
                + sum(
                    a * np.cos(k * theta + ph)
                    for k, a, ph in zip((2, 3, 4), amp, phase, strict=True)
                )
            )
            dist = np.sqrt(du * du + dv * dv)
            # A ragged edge: within ±1.5 px of the outline a pixel drops out with probability 1/2.
            border = (dist >= radius - 1.5) & (dist < radius + 1.5)
            ragged = border & (self._rng.random(dist.shape) < 0.5)
            patch = depth[v0:v1, u0:u1]
            patch[(dist < radius - 1.5) | ragged] = 0.0
            self._patch_edge_outliers(patch, border & ~ragged)
            boxes.append((v0, v1, u0, u1))
        return boxes

    def _patch_edge_outliers(self, patch: np.ndarray, border: np.ndarray) -> None:
        """``patch_edge_outlier_share`` of the kept ``border`` pixels (with depth) take a
        disparity error of ±U(0.5, 3) px: z' = f·B / (f·B/z + e), in front (e > 0) or behind."""
        share = self.artifacts.patch_edge_outlier_share
        if share <= 0.0:
            return
        kept = border & (patch > 0.0)
        rng = self._outlier_rng
        hit = kept & (rng.random(kept.shape) < share)
        n = int(np.count_nonzero(hit))
        if n == 0:
            return
        fb = self.intrinsics.fx * self.baseline_m  # px·m: disparity = f·B/z
        err_px = rng.uniform(0.5, 3.0, n) * rng.choice((-1.0, 1.0), n)
        disparity = fb / patch[hit] + err_px  # > 0: f·B/z ≥ 7 px within the 3 m range
        patch[hit] = (fb / disparity).astype(np.float32)

    def _quantise(self, depth: np.ndarray) -> np.ndarray:
        # Nearer than MinZ the disparity lies beyond the matcher's search: no depth, never a
        # clipped one. Only what falls nearer is cut: a patch border's outlier in front of a wall
        # at 0.3 m (0.288 m at +3 px) is reported, as by a D435, and as those behind it are.
        in_range = (depth >= self.min_range_m) & (depth <= self.max_range_m)
        scaled = depth * np.float32(1.0 / self.depth_units_m) + np.float32(0.5)
        scaled[~in_range] = 0.0
        return scaled.astype(np.uint16)


@dataclass(frozen=True, slots=True, init=False)
class _WallGeometry:
    """The wall frame seen from the camera, in the forms the casts need."""

    r: np.ndarray  # R_cam_wall
    o: np.ndarray  # wall origin in the camera frame
    n: np.ndarray  # wall normal (into the wall) in the camera frame
    dn: float  # n·o: distance of the camera centre from the front plane (> 0 in front)
    g1: np.ndarray  # a = (g1·r)/(n·r) is the front-plane hit's wall x for the ray r
    g2: np.ndarray  # ... and wall y
    cam_in_wall: np.ndarray
    right_in_wall: np.ndarray  # the right imager's centre (B, 0, 0)_cam in wall coordinates

    def back_plane(self, scene: Scene) -> tuple[np.ndarray, float]:
        """The back wall as m·p = h in the camera frame."""
        n_b, h_b = _back_plane_in_wall(scene)
        m = self.r @ n_b
        return m, h_b + float(m @ self.o)

    def __init__(self, t_cam_wall: np.ndarray, baseline_m: float) -> None:
        r = t_cam_wall[:3, :3]
        o = t_cam_wall[:3, 3]
        n = r[:, 2]
        dn = float(n @ o)
        # hit point p = (dn/(n·r))·r, so a = e1·(p − o) = ((dn·e1 − (e1·o)·n)·r)/(n·r).
        g1 = dn * r[:, 0] - float(r[:, 0] @ o) * n
        g2 = dn * r[:, 1] - float(r[:, 1] @ o) * n
        for name, value in (
            ("r", r),
            ("o", o),
            ("n", n),
            ("dn", dn),
            ("g1", g1),
            ("g2", g2),
            ("cam_in_wall", -o @ r),
            ("right_in_wall", (np.array([baseline_m, 0.0, 0.0]) - o) @ r),
        ):
            object.__setattr__(self, name, value)


def _circle(hole: Hole, z_m: float) -> np.ndarray:
    ang = np.linspace(0.0, 2.0 * np.pi, _RIM_SAMPLES, endpoint=False)
    return np.column_stack(
        (
            hole.x_m + hole.radius_m * np.cos(ang),
            hole.y_m + hole.radius_m * np.sin(ang),
            np.full(ang.shape, z_m),
        )
    )


def _back_plane_in_wall(scene: Scene) -> tuple[np.ndarray, float]:
    """The back wall as n_b·p = h_b in wall coordinates: through (0, 0, back_wall_m), turned by
    ``back_wall_tilt_deg`` about the wall's x axis."""
    tilt = math.radians(scene.back_wall_tilt_deg)
    n_b = np.array([0.0, -math.sin(tilt), math.cos(tilt)])
    return n_b, float(n_b[2] * (scene.back_wall_m or 0.0))


def _on_material(scene: Scene, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Whether wall-plane points (x, y) fall on the wall's material (inside it, in no hole)."""
    solid = (np.abs(x) <= scene.width_m / 2.0) & (np.abs(y) <= scene.height_m / 2.0)
    for hole in scene.holes:
        solid &= (x - hole.x_m) ** 2 + (y - hole.y_m) ** 2 >= hole.radius_m**2
    return solid
