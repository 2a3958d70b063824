"""Pose fusion: a 30–90 Hz hole pose turned into a fresh T_cam_hole every 4 ms cycle.

fusion = "base" (default): each camera observation T_cam_hole, taken at capture time t_c, is
moved into robot BASE with the TCP pose the robot reported at t_c (interpolated in the recent
RIst history) and the camera mount:

    T_base_hole = T_base_tcp(t_c) · T_tcp_cam · T_cam_hole(t_c)

The hole does not move, so every cycle the servo sees T_cam_hole(now) = (T_base_tcp(now) ·
T_tcp_cam)⁻¹ · T_base_hole, from the RIst of the packet it is answering: the error follows the
robot's motion at 250 Hz instead of jumping at the camera rate, and the camera's latency does
not turn into servo lag.

fusion = "camera": the latest T_cam_hole is used as it is until the next frame (the paper's
set-up); the error is then up to one camera period old.

An observation is *doubtful* (not used, counted) when the detector found nothing, its quality is
below the threshold, the RIst history does not cover its capture time, or it jumps away from the
current estimate by more than max_jump_m / max_jump_deg. A jump that the next frames confirm
(``confirm_frames`` in a row agreeing with each other) is accepted: the hole estimate was wrong,
not the new frames. Pure: times are arguments.

Averaging ("base" only, ``average_frames`` N > 1): the hole does not move in BASE, so the
estimate is the running mean of the accepted observations (up to N, then each new one weighs
1/N: exponential; position linear, rotation geodesic), not the newest alone. A D435's per-frame
centre noise at 0.6 m with mixed pixels and rim dropouts, 0.4-0.8 mm RMS, falls by about
sqrt(1/(2N - 1)), so that the insertion's 0.5 mm alignment band can hold for its 0.5 s. The
cost is lag: a real shift of the hole shows fully only after a few N frames (N = 5 let a 3 mm
shift while inserting go unaborted, tests/service/test_insertion_core.py; 3 does not). A
confirmed jump starts the mean afresh (a new hole, or the old estimate wrong); camera fusion is
not averaged (its frame moves).
"""

from __future__ import annotations

import math
from collections import deque
from typing import Literal, NamedTuple

import numpy as np

from fvs_rsi import rot3
from fvs_rsi.pose import interpolate

FusionMode = Literal["base", "camera"]


class PoseHistory:
    """The last robot TCP poses with their times (seconds on the caller's clock).

    Kept as floats (rot3.Pose, metres): the service adds one every 4 ms, and a 4x4 numpy array
    per packet would cost more than the rest of the bookkeeping. ``at`` (once per camera frame)
    builds the 4x4s it interpolates from these same floats."""

    def __init__(self, capacity: int = 256) -> None:
        self._items: deque[tuple[float, rot3.Pose]] = deque(maxlen=capacity)

    def add(self, time_s: float, t_base_tcp: np.ndarray) -> None:
        self._items.append((time_s, rot3.of_rows(np.asarray(t_base_tcp, dtype=float).tolist())))

    def add_pose(self, time_s: float, pose: rot3.Pose) -> None:
        """``add`` of a pose already in floats (rotation, position in metres)."""
        self._items.append((time_s, pose))

    def clear(self) -> None:
        self._items.clear()

    def at(self, time_s: float, tolerance_s: float) -> np.ndarray | None:
        """The TCP pose at ``time_s``: interpolated between the two samples around it, the
        nearest end sample within ``tolerance_s`` outside the covered span, else None."""
        items = self._items
        if not items:
            return None
        t_first, pose_first = items[0]
        t_last, pose_last = items[-1]
        if time_s >= t_last:
            return _matrix(pose_last) if time_s - t_last <= tolerance_s else None
        if time_s <= t_first:
            return _matrix(pose_first) if t_first - time_s <= tolerance_s else None
        # Newest first: capture times are a few tens of ms old, so this ends after a few steps.
        later_t, later_pose = t_last, pose_last
        for i in range(len(items) - 2, -1, -1):
            t_i, pose_i = items[i]
            if t_i <= time_s:
                s = (time_s - t_i) / (later_t - t_i) if later_t > t_i else 0.0
                return interpolate(_matrix(pose_i), _matrix(later_pose), s)
            later_t, later_pose = t_i, pose_i
        return None


def _matrix(pose: rot3.Pose) -> np.ndarray:
    return np.array(rot3.transform_rows(*pose))


# A NamedTuple, not a frozen dataclass: as immutable, and built in a quarter of the time (one
# or more a packet, issue 14).
class FusedPose(NamedTuple):
    """The hole pose for this cycle, as floats (rot3.Pose, metres); ``t_cam_hole`` builds the
    4x4 on demand (the 4 ms path needs only the floats)."""

    cam_hole: rot3.Pose | None  # T_cam_hole; None: no pose to steer on
    doubt: str | None  # why not to trust it this cycle; None = trusted
    age_s: float | None  # age of the newest accepted observation
    # T_base_hole when fusion moved the estimate into BASE: the accepted estimate itself, the
    # same object until the next accepted frame (cam_hole is this seen from the camera now).
    base_hole: rot3.Pose | None = None

    @classmethod
    def of_matrix(cls, t_cam_hole: np.ndarray, doubt: str | None, age_s: float | None) -> FusedPose:
        return cls(rot3.of_rows(np.asarray(t_cam_hole, dtype=float).tolist()), doubt, age_s)

    @property
    def t_cam_hole(self) -> np.ndarray | None:
        """``cam_hole`` as a 4x4."""
        return None if self.cam_hole is None else _matrix(self.cam_hole)


class Fusion:
    def __init__(
        self,
        mode: FusionMode,
        t_tcp_cam: np.ndarray,
        max_age_s: float,
        min_quality: float,
        max_jump_m: float,
        max_jump_deg: float,
        history_tolerance_s: float = 0.012,
        confirm_frames: int = 3,
        average_frames: int = 1,
    ) -> None:
        self.mode = mode
        self._t_tcp_cam = t_tcp_cam
        self._mount = rot3.of_rows(np.asarray(t_tcp_cam, dtype=float).tolist())
        self._max_age_s = max_age_s
        self._min_quality = min_quality
        self._max_jump_m = max_jump_m
        self._max_jump_deg = max_jump_deg
        self._tolerance_s = history_tolerance_s
        self._confirm_frames = confirm_frames
        self._average_frames = average_frames if mode == "base" else 1
        self._averaged = 0  # observations in the running mean so far (up to _average_frames)
        self.history = PoseHistory()
        # The accepted estimate: T_base_hole ("base") or T_cam_hole ("camera").
        self._estimate: np.ndarray | None = None
        self._estimate_f: rot3.Pose | None = None  # the same as floats (rot3), for every cycle
        self._estimate_time_s: float | None = None
        self._pending: list[np.ndarray] = []
        self._last_rejection: str | None = None
        self.counts = {
            "accepted": 0,
            "not_found": 0,
            "low_quality": 0,
            "no_tcp_pose": 0,
            "outlier": 0,
        }

    def reset(self) -> None:
        self.history.clear()
        self._estimate = None
        self._estimate_f = None
        self._estimate_time_s = None
        self._pending = []
        self._averaged = 0
        self._last_rejection = None

    def on_observation(
        self, capture_time_s: float, found: bool, t_cam_hole: np.ndarray | None, quality: float
    ) -> str:
        """Take one camera observation; returns what became of it (a key of ``counts``)."""
        if not found or t_cam_hole is None:
            return self._reject("not_found")
        if not quality >= self._min_quality:
            return self._reject("low_quality")
        if self.mode == "base":
            t_base_tcp = self.history.at(capture_time_s, self._tolerance_s)
            if t_base_tcp is None:
                return self._reject("no_tcp_pose")
            candidate = t_base_tcp @ self._t_tcp_cam @ t_cam_hole
        else:
            candidate = t_cam_hole
        if self._estimate is not None and self._jumps(self._estimate, candidate):
            # Frames that jump together are a moved (or a first wrong) estimate, not outliers.
            if self._pending and self._jumps(self._pending[-1], candidate):
                self._pending = []
            self._pending.append(candidate)
            if len(self._pending) < self._confirm_frames:
                return self._reject("outlier")
            self._averaged = 0  # confirmed: the mean starts again from this frame
        self._pending = []
        self._averaged = min(self._averaged + 1, self._average_frames)
        if self._estimate is not None and self._averaged > 1:
            # Running mean over the last _averaged observations (an exponential one once full).
            candidate = interpolate(self._estimate, candidate, 1.0 / self._averaged)
        self._estimate = candidate
        self._estimate_f = rot3.of_rows(candidate.tolist())
        self._estimate_time_s = capture_time_s
        self._last_rejection = None
        self.counts["accepted"] += 1
        return "accepted"

    def current(
        self,
        now_s: float,
        t_base_tcp_now: np.ndarray | None,
        base_cam_now: rot3.Pose | None = None,
    ) -> FusedPose:
        """T_cam_hole for the cycle being answered, and whether to trust it. The TCP pose now
        as a 4x4, or the camera's pose now, T_base_tcp·T_tcp_cam, as floats (``base_cam_now``,
        what the service passes: it has the product anyway); neither: no TCP pose."""
        if self._estimate is None or self._estimate_f is None or self._estimate_time_s is None:
            return FusedPose(None, "no hole pose yet", None)
        age_s = now_s - self._estimate_time_s
        if self.mode == "base":
            if base_cam_now is None:
                if t_base_tcp_now is None:
                    return FusedPose(None, "no TCP pose in this packet", age_s)
                base_cam_now = rot3.compose(rot3.of_rows(t_base_tcp_now.tolist()), self._mount)
            # (T·M)⁻¹·T_base_hole on floats: this runs every 4 ms.
            cam_hole = rot3.relative(base_cam_now, self._estimate_f)
            base_hole: rot3.Pose | None = self._estimate_f
        else:
            cam_hole, base_hole = self._estimate_f, None
        doubt = None
        if age_s > self._max_age_s:
            doubt = f"hole pose is {age_s:.3f} s old" + (
                f" (last frame: {self._last_rejection})" if self._last_rejection else ""
            )
        return FusedPose(cam_hole, doubt, age_s, base_hole)

    def _reject(self, kind: str) -> str:
        self.counts[kind] += 1
        self._last_rejection = kind
        return kind

    def _jumps(self, a: np.ndarray, b: np.ndarray) -> bool:
        (ra, pa), (rb, pb) = rot3.of_rows(a.tolist()), rot3.of_rows(b.tolist())
        if math.dist(pa, pb) > self._max_jump_m:
            return True
        return rot3.relative_angle_deg(ra, rb) > self._max_jump_deg
