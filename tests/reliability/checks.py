"""What every fault scenario checks, read from the service's own per-cycle records.

``ServiceCore.records`` holds, for every new robot cycle the service answered, the RIst of the
packet and the RKorr it sent back (exactly what went on the wire, 4 decimals), the supervisor's
state and the vision age. From them and the scene's ground truth (the hole where
sim.paper_scenario put it) this module derives:

- the camera's and the TCP's motion per cycle if the robot applies each RKorr (#RELATIVE, the
  project's correction semantics in fvs_rsi.control.rkorr): never above v_max·τ / w_max·τ;
- the smoothness of the supervisor's ramps: the magnitude of the sent camera step changes by at
  most decel·τ² (translation) and alpha_decel·τ² (rotation) per cycle while it ramps, plus what
  the wire's 4 decimals can add;
- the true position error of the camera against the goal, to see the loop converge.
"""

from __future__ import annotations

import csv
import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fvs_rsi.analysis.run_metrics import pose_errors
from fvs_rsi.config import Settings
from fvs_rsi.control.features import desired_transform
from fvs_rsi.control.rkorr import apply_relative_correction
from fvs_rsi.pose import invert, pose_to_matrix, rotation_angle_deg
from fvs_rsi.service.core import CycleRecord
from sim import paper_scenario

# What the wire's 4 decimals (0.1 µm, 1e-4° per component, the rotation swinging the 80 mm
# mount) can add to or take from a camera step: < 0.5 µm and < 2e-4°.
WIRE_M = 0.5e-6
WIRE_DEG = 2e-4
# The emulator's summary rounds its step figures to 4 decimals.
SUMMARY_ROUNDING = 1e-4

RAMP_STATES = frozenset({"ramping", "holding"})
# What the robot rejects an answer for, besides lateness (stale_ipoc, counted as late cycles).
REJECTED_KINDS = ("malformed", "non_finite", "absurd", "missing_rkorr", "wrong_type")


@dataclass(frozen=True)
class SentSteps:
    """Per answered cycle: time (s, the service's clock), IPOC, state, and the motion the sent
    RKorr makes: camera translation (mm) and rotation (deg), TCP translation (mm)."""

    t_s: np.ndarray
    ipoc: list[str]
    state: list[str]
    camera_mm: np.ndarray
    camera_deg: np.ndarray
    tcp_mm: np.ndarray
    finite: bool
    t_base_tcp: list[np.ndarray]

    def __len__(self) -> int:
        return len(self.t_s)

    @property
    def speed_mm(self) -> np.ndarray:
        """What v_max·τ caps: the larger of the camera's and the TCP's translation."""
        return np.maximum(self.camera_mm, self.tcp_mm)

    def after(self, t_s: float) -> np.ndarray:
        """Indices of the cycles at or after ``t_s``."""
        return np.flatnonzero(self.t_s >= t_s)


def sent_steps(records: Sequence[CycleRecord], settings: Settings) -> SentSteps:
    mount = settings.camera.mount.matrix()
    frame = settings.rsi.correction_frame
    cam_mm, cam_deg, tcp_mm, poses = [], [], [], []
    finite = True
    for r in records:
        finite = finite and all(math.isfinite(v) for v in (*r.rist, *r.korr))
        x, y, z, a, b, c = r.rist
        t = pose_to_matrix(x * 1e-3, y * 1e-3, z * 1e-3, a, b, c)
        k = r.korr
        t_next = apply_relative_correction(t, np.array(k[:3]) * 1e-3, k[3:], frame)
        moved = invert(t @ mount) @ (t_next @ mount)
        cam_mm.append(float(np.linalg.norm(moved[:3, 3])) * 1e3)
        cam_deg.append(rotation_angle_deg(moved[:3, :3]))
        tcp_mm.append(math.hypot(*k[:3]))
        poses.append(t)
    return SentSteps(
        t_s=np.array([r.t_s for r in records], dtype=float),
        ipoc=[r.ipoc for r in records],
        state=[r.state for r in records],
        camera_mm=np.array(cam_mm),
        camera_deg=np.array(cam_deg),
        tcp_mm=np.array(tcp_mm),
        finite=finite,
        t_base_tcp=poses,
    )


def max_step(steps: SentSteps) -> tuple[float, float]:
    """The largest camera-or-TCP translation (mm) and rotation (deg) sent in one cycle."""
    if not len(steps):
        return 0.0, 0.0
    return (
        float(max(steps.camera_mm.max(), steps.tcp_mm.max())),
        float(steps.camera_deg.max()),
    )


def assert_within_limits(steps: SentSteps, settings: Settings) -> None:
    ctl = settings.control
    assert steps.finite, "a non-finite value was sent"
    mm, deg = max_step(steps)
    assert mm <= ctl.v_max * ctl.cycle_s * 1e3 + 1e-9, f"step {mm} mm above v_max·τ"
    assert deg <= ctl.w_max * ctl.cycle_s + 1e-9, f"step {deg} deg above w_max·τ"


def assert_emulator_within_limits(emu: dict, settings: Settings) -> None:
    """The robot's side: its largest commanded TCP step, and no answer it had to reject as
    malformed, non-finite or absurd."""
    ctl = settings.control
    assert emu["max_step_mm"] <= ctl.v_max * ctl.cycle_s * 1e3 + SUMMARY_ROUNDING, emu
    assert emu["max_step_deg"] <= ctl.w_max * ctl.cycle_s + SUMMARY_ROUNDING, emu
    for kind in REJECTED_KINDS:
        assert not emu["invalid"].get(kind), (kind, emu["invalid"])


@dataclass(frozen=True)
class RampChanges:
    """Per answered cycle from the second: the change of the camera step's magnitude (m, deg)
    from the previous answered cycle; whether the supervisor was ramping down or holding; and
    whether the robot went on moving in between (the previous answered cycle was the one just
    before and it was not late). Where it did not, the robot stood still (it applies nothing in
    a lost or late cycle, HOLDON = 0), so the step is judged against rest instead."""

    d_m: np.ndarray
    d_deg: np.ndarray
    ramping: np.ndarray
    continuous: np.ndarray
    camera_m: np.ndarray  # the step itself, m
    camera_deg: np.ndarray


def ramp_changes(
    steps: SentSteps, ipoc_step: int = 4, late_ipocs: frozenset[str] = frozenset()
) -> RampChanges:
    ipocs = np.array([int(v) for v in steps.ipoc], dtype=np.int64)
    late = np.array([v in late_ipocs for v in steps.ipoc[:-1]], dtype=bool)
    return RampChanges(
        d_m=np.diff(steps.camera_mm) * 1e-3,
        d_deg=np.diff(steps.camera_deg),
        ramping=np.array([s in RAMP_STATES for s in steps.state[1:]], dtype=bool),
        continuous=(np.diff(ipocs) == ipoc_step) & ~late,
        camera_m=steps.camera_mm[1:] * 1e-3,
        camera_deg=steps.camera_deg[1:],
    )


def max_ramp_down(
    steps: SentSteps, ipoc_step: int = 4, late_ipocs: frozenset[str] = frozenset()
) -> float:
    """The largest per-cycle fall of the step (µm) while the supervisor ramped or held."""
    rc = ramp_changes(steps, ipoc_step, late_ipocs)
    mask = rc.ramping & rc.continuous
    return max(0.0, float(-rc.d_m[mask].min(initial=0.0))) * 1e6


def assert_smooth(
    steps: SentSteps,
    settings: Settings,
    ipoc_step: int = 4,
    late_ipocs: frozenset[str] = frozenset(),
) -> None:
    """Never a jump: the step grows by at most decel·τ² a cycle (from the previous step, or from
    rest after the robot stood still), and while the supervisor ramps down or holds it shrinks
    by at most that much."""
    tau = settings.control.cycle_s
    dv_m = settings.safety.decel * tau * tau
    dw_deg = settings.safety.alpha_decel * tau * tau
    rc = ramp_changes(steps, ipoc_step, late_ipocs)
    grow_m = np.where(rc.continuous, rc.d_m, rc.camera_m).max(initial=0.0)
    grow_deg = np.where(rc.continuous, rc.d_deg, rc.camera_deg).max(initial=0.0)
    assert grow_m <= dv_m + WIRE_M, f"the step grew by {grow_m * 1e6:.3f} µm in one cycle"
    assert grow_deg <= dw_deg + WIRE_DEG, f"the step grew by {grow_deg:.5f} deg in one cycle"
    mask = rc.ramping & rc.continuous
    fall_m = -rc.d_m[mask].min(initial=0.0)
    fall_deg = -rc.d_deg[mask].min(initial=0.0)
    assert fall_m <= dv_m + WIRE_M, f"ramp-down dropped {fall_m * 1e6:.3f} µm in one cycle"
    assert fall_deg <= dw_deg + WIRE_DEG, f"ramp-down dropped {fall_deg:.5f} deg in one cycle"


def position_error_mm(steps: SentSteps, settings: Settings) -> np.ndarray:
    """The camera's true position error against the goal, per answered cycle."""
    hole = paper_scenario.hole_in_base()
    mount = settings.camera.mount.matrix()
    t_des = desired_transform(settings.target)
    return np.array([pose_errors(invert(t @ mount) @ hole, t_des)[0] for t in steps.t_base_tcp])


def speed_before(steps: SentSteps, t_s: float) -> float:
    """The speed (mm per cycle) of the last answered cycle before ``t_s``."""
    before = np.flatnonzero(steps.t_s < t_s)
    return float(steps.speed_mm[before[-1]]) if before.size else 0.0


def recovery_s(steps: SentSteps, fault_end_s: float, speed_mm: float) -> float | None:
    """From the end of a fault to the first cycle tracking again at ``speed_mm`` per cycle
    (the speed before the fault, less 1 %): None if it never gets back there."""
    for i in steps.after(fault_end_s):
        if steps.state[i] == "tracking" and steps.speed_mm[i] >= 0.99 * speed_mm:
            return float(steps.t_s[i] - fault_end_s)
    return None


# RSol in the emulator's trajectory CSV has 4 decimals: two rounded poses differ from the true
# step by < 1 µm at the camera.
RSOL_ROUNDING_M = 1e-6


@dataclass(frozen=True)
class RobotSide:
    """What the robot did, per closed cycle, from the emulator's --trajectory CSV."""

    camera_mm: np.ndarray  # the camera's commanded motion, RSol to RSol (0 in a late cycle)
    late: np.ndarray  # per closed cycle (one more than camera_mm: the last has no next RSol)
    late_ipocs: frozenset[str]
    error_mm: np.ndarray  # per closed cycle: the camera's true position error (from RIst)


def robot_side(trajectory_csv: Path, settings: Settings) -> RobotSide:
    with trajectory_csv.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    mount = settings.camera.mount.matrix()
    names = ("x_mm", "y_mm", "z_mm", "a_deg", "b_deg", "c_deg")
    poses, error_mm = [], []
    hole, t_des = paper_scenario.hole_in_base(), desired_transform(settings.target)
    for row in rows:
        x, y, z, a, b, c = (float(row[f"rsol_{n}"]) for n in names)
        poses.append(pose_to_matrix(x * 1e-3, y * 1e-3, z * 1e-3, a, b, c) @ mount)
        x, y, z, a, b, c = (float(row[f"rist_{n}"]) for n in names)
        t_cam = pose_to_matrix(x * 1e-3, y * 1e-3, z * 1e-3, a, b, c) @ mount
        error_mm.append(pose_errors(invert(t_cam) @ hole, t_des)[0])
    moved = [
        float(np.linalg.norm((invert(p0) @ p1)[:3, 3])) * 1e3
        for p0, p1 in itertools.pairwise(poses)
    ]
    late = [row["late"] == "1" for row in rows]
    return RobotSide(
        np.array(moved),
        np.array(late, dtype=bool),
        frozenset(row["ipoc"] for row, is_late in zip(rows, late, strict=True) if is_late),
        np.array(error_mm),
    )


def assert_robot_never_jumps_up(camera_mm: np.ndarray, settings: Settings) -> float:
    """The robot's commanded camera motion never grows by more than decel·τ² a cycle (it may
    fall to zero at once: a late cycle). Returns the largest growth, µm."""
    tau = settings.control.cycle_s
    dv_m = settings.safety.decel * tau * tau
    grow_m = float(np.diff(camera_mm).max(initial=0.0)) * 1e-3
    assert grow_m <= dv_m + RSOL_ROUNDING_M, f"the robot's step grew by {grow_m * 1e6:.2f} µm"
    return grow_m * 1e6


def step_figures(
    steps: SentSteps, ipoc_step: int = 4, late_ipocs: frozenset[str] = frozenset()
) -> dict[str, float]:
    """The figures every scenario reports about what it sent."""
    mm, deg = max_step(steps)
    return {
        "max_step_mm": round(mm, 4),
        "max_step_deg": round(deg, 4),
        "max_ramp_um": round(max_ramp_down(steps, ipoc_step, late_ipocs), 2),
    }


def assert_converging(
    steps: SentSteps, settings: Settings, from_s: float, rate_mm_s: float = 2.0
) -> tuple[float, float]:
    """After ``from_s`` the camera closes in on the goal by at least ``rate_mm_s`` on average.
    The servo runs at up to 50 mm/s here; each late cycle on a loaded machine makes the robot
    stand still and the step ramp up again from rest, so over UDP the default asks only for a
    steady approach. Returns the figures: the true position error at ``from_s`` and at the end
    (mm) and the mean approach speed between (mm/s)."""
    err = position_error_mm(steps, settings)
    after = steps.after(from_s)
    assert after.size > 10, "no answered cycles after the fault"
    first, last = int(after[0]), int(after[-1])
    span_s = steps.t_s[last] - steps.t_s[first]
    assert err[last] < err[first] - rate_mm_s * span_s, (err[first], err[last], span_s)
    return {
        "error_mm": (round(float(err[first]), 1), round(float(err[last]), 1)),
        "approach_mm_s": round(float(err[first] - err[last]) / span_s, 1),
    }
