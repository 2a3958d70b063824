"""The service's per-packet work, sans I/O: bytes and a time in, the answer's bytes out.

This is what ``datagram_received`` calls inline, once per robot packet (every 4 ms):

    parse <Rob> → IPOC bookkeeping → RIst plausible? (rist_gate) into the pose history →
    fused T_cam_hole → new hole? (new_hole) → FeatureServo step → supervisor (trust, ramps,
    stops that brake) → fit into v_max·τ / w_max·τ → smoothing (the step changes by at most
    decel·τ² a cycle, whatever the cause) → camera step as RKorr (BASE/TOOL) → POSCORR envelope
    with the braking distance reserved → last check (finite, ≤ v_max·τ / w_max·τ as sent) →
    <Sen> bytes

No socket, no clock, no asyncio: the adapter passes the receive time and the vision
observations in, and sends what comes out. Every packet whose IPOC can be read gets an answer:
a new cycle gets the supervised correction; a duplicate, a stale (older IPOC) or a malformed
packet gets a zero correction, so a correction is never applied twice and the robot's late
counter does not climb.

No environment either: the core is configured from the sections it is given. Each Reply
carries a CycleEvent saying what the answer was and what changed (fvs_rsi/service/events.py),
so callers need not reach into the fusion, session or supervisor.
"""

from __future__ import annotations

import math
import operator
from dataclasses import dataclass

import numpy as np

from fvs_rsi import rot3
from fvs_rsi.config import (
    CameraConfig,
    ControlConfig,
    InsertionConfig,
    RsiConfig,
    SafetyConfig,
    Settings,
    TargetConfig,
    VisionConfig,
)
from fvs_rsi.control.correction import correction_frame, step_to_rkorr
from fvs_rsi.control.fusion import FusedPose, Fusion
from fvs_rsi.control.new_hole import NewHoleGate
from fvs_rsi.control.rist_gate import RistGate
from fvs_rsi.control.rkorr import apply_increment
from fvs_rsi.control.servo import FeatureServo
from fvs_rsi.control.smoothing import StepSmoother
from fvs_rsi.control.supervisor import State, Supervisor
from fvs_rsi.pose import invert, matrix_to_pose
from fvs_rsi.protocol.errors import ProtocolError
from fvs_rsi.protocol.rob import Pose6, parse_rob_cycle
from fvs_rsi.protocol.sen import sen_bytes
from fvs_rsi.protocol.session import CycleKind, RsiSession, SessionCounters
from fvs_rsi.rot3 import Rot, Vec3
from fvs_rsi.service.events import CycleEvent, CycleRecord, EventKind, RecordSink, Reply
from fvs_rsi.service.insertion_hook import InsertionHook

__all__ = ["SESSION_GAP_S", "CoreCounters", "CycleEvent", "CycleRecord", "Reply", "ServiceCore"]

# Silence longer than this between packets ends an RSI session (RSI_OFF, a robot-side stop, a
# network outage past the Timeout budget): the next packet starts a new one from rest.
SESSION_GAP_S = 0.5

# The wire carries 4 decimals (0.1 µm, 1e-4°). Values are put on that grid *before* the last
# check, so what is checked is exactly what is sent. What the grid leaves out is carried into the
# next cycle's values (error feedback) rather than dropped: with β' = 0.001 the servo's tail
# steps fall below one quantum once the error is under 0.1 mm / 0.1°, and dropping them would
# stall the approach there.
_WIRE_DECIMALS = 4
_WIRE_SCALE = 10.0**_WIRE_DECIMALS

# The zero RKorr (X Y Z mm, A B C deg), told apart by identity: every zero answer is this tuple.
_ZERO_KORR: Pose6 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
_DEG_PER_RAD = 180.0 / math.pi
_ZERO3: Vec3 = (0.0, 0.0, 0.0)

_REST: rot3.Pose = (rot3.IDENTITY, (0.0, 0.0, 0.0))
_copysign = math.copysign
_ROUNDER = 1.5 * 2.0**52  # (y + _ROUNDER) − _ROUNDER is round(y) for |y| < 2⁵¹ (_on_grid)

# The proposal is fitted this far inside v_max·τ / w_max·τ before smoothing, so the wire's
# rounding (< 0.1 µm per component) never pushes the sent step over the limit: the last check
# then passes as it is and the change bound is not broken by a late rescale.
_FIT = 0.998


@dataclass(slots=True)
class CoreCounters:
    cycles: int = 0  # new robot cycles answered with a supervised correction
    zero_answers: int = 0  # duplicates, stale, malformed-with-IPOC, IPOC-only
    unanswerable: int = 0  # malformed and no IPOC to answer with
    vetoed: int = 0  # steps the last check refused (sent as zero instead)
    sessions: int = 0
    envelope_stops: int = 0  # stops begun because the braking distance reached the envelope
    hard_stops: int = 0  # Stop = 1 at once, without a ramp: non-finite output, internal error
    implausible_rist: int = 0  # cycles answered on the last plausible pose instead
    new_holes: int = 0  # confirmed jumps of the hole estimate: stopped, settled, approached anew
    discounted: int = 0  # answers the robot reported late (Delay D): taken out of the mirror
    max_step_mm: float = 0.0
    max_step_deg: float = 0.0


class ServiceCore:
    """One robot's RSI answers: ``on_datagram(data, now_s)`` per packet, ``on_observation`` per
    camera frame.

    Configured from a ``Settings`` or from its sections (``rsi=``, ``control=``, ...; a section
    given here wins over the one in ``settings``, one given nowhere is at its default): neither
    way reads the environment or a file. ``records``: where one CycleRecord per new cycle goes
    (None: nowhere).
    """

    def __init__(
        self,
        settings: Settings | None = None,
        *,
        rsi: RsiConfig | None = None,
        control: ControlConfig | None = None,
        target: TargetConfig | None = None,
        camera: CameraConfig | None = None,
        vision: VisionConfig | None = None,
        safety: SafetyConfig | None = None,
        records: RecordSink | None = None,
        insertion: InsertionConfig | None = None,
    ) -> None:
        rsi = rsi or (settings.rsi if settings else RsiConfig())
        ctl = self._control = control or (settings.control if settings else ControlConfig())
        target = target or (settings.target if settings else TargetConfig())
        camera = camera or (settings.camera if settings else CameraConfig())
        v = vision or (settings.vision if settings else VisionConfig())
        s = safety or (settings.safety if settings else SafetyConfig())
        self._sentype = rsi.sentype
        self._extra = dict(rsi.extra_answer)
        self._max_datagram = rsi.max_datagram
        self._frame = rsi.correction_frame
        m = camera.mount
        self._t_tcp_cam = m.matrix()
        # The mount as floats for the per-cycle arithmetic (rot3): R_tcp_cam, and the camera
        # origin in the TCP frame, m.
        self._mount = rot3.of_rows(self._t_tcp_cam.tolist())
        self._r_tcp_cam, self._lever_tcp = self._mount
        self._max_step_mm = ctl.v_max * ctl.cycle_s * 1e3
        self._max_step_deg = ctl.w_max * ctl.cycle_s
        lim = rsi.poscorr
        self._lower_m = lim.lower_m
        self._upper_m = lim.upper_m
        self._max_rot_deg = lim.max_rot_deg
        self.fusion = Fusion(
            v.fusion, self._t_tcp_cam, v.max_age_s, v.min_quality, v.max_jump_m, v.max_jump_deg,
            average_frames=v.average_frames,
        )  # fmt: skip
        self.servo = FeatureServo(ctl, target)
        self.supervisor = Supervisor(ctl.cycle_s, s.decel, s.alpha_decel, s.stop_cycles)
        ins = insertion or (settings.insertion if settings else InsertionConfig())
        # Issue 16: the insertion task rides on the servo cycle (None: alignment only).
        self.insertion = (
            InsertionHook(ins, ctl, s, v, target, self.supervisor) if ins.enabled else None
        )
        self.smoother = StepSmoother(ctl.cycle_s, s.decel, s.alpha_decel)
        self.rist_gate = RistGate(s.reach_m, s.robot_speed, s.robot_turn_rate, ctl.cycle_s)
        self.new_hole = NewHoleGate(
            v.max_jump_m, v.max_jump_deg, math.ceil(s.settle_s / ctl.cycle_s)
        )
        self._sent_dp = self._sent_drot = _ZERO3  # the camera step sent last cycle
        self.session = RsiSession()
        self.counters = CoreCounters()
        # The correction summed since the session started, as the robot's POSCORR sums it: only
        # what the robot applied (see _discount_late_answer). Rotation and translation (m), floats.
        self._acc: rot3.Pose = _REST
        self._acc_before: rot3.Pose | None = None  # _acc before the last non-zero answer
        # An upper bound (deg) on _acc's angle, and how far it may be above it (see _turn_bound).
        self._acc_turn: tuple[rot3.Pose, float, float] = (_REST, 0.0, 0.0)
        self._korr_deg = 0.0  # the angle of R(A, B, C) of the RKorr the last check passed
        # This cycle's F and ℓ (correction.correction_frame), and the last conversion _fit made
        # (the step's floats and its RKorr), which _to_wire reuses when the smoother passes the
        # fitted step through unchanged.
        self._korr_frame: tuple[Rot, Vec3] = (rot3.IDENTITY, self._lever_tcp)
        self._fitted: tuple[Vec3, Vec3, tuple[float, ...]] | None = None
        self._wire_rest = [0.0] * 6  # what the wire's grid left out of the last RKorr, mm/deg
        # R(A, B, C) of the RKorr last checked (see _increment_rot), and _fit_bound's slack
        # for the rounding (|ℓ| is |t_M| in either correction frame).
        self._last_increment: tuple[tuple[float, ...] | None, Rot] = (None, rot3.IDENTITY)
        self._fit_slack_mm = 1e-6 * (1.0 + math.hypot(*self._lever_tcp))
        self._lever_mm = math.hypot(*self._lever_tcp) * 1e3
        self._fit_mm = _FIT * self._max_step_mm
        self._fit_rad = math.radians(_FIT * self._max_step_deg)
        self._last_packet_s: float | None = None
        self.last_error_norm: float | None = None
        self.last_vision_age_s: float | None = None
        self._records = records
        # T_base_hole the servo drives on instead of the camera's estimate (see hold_hole).
        self._held_hole: np.ndarray | None = None

    # -- inputs -------------------------------------------------------------------------------
    def on_observation(
        self, capture_time_s: float, found: bool, t_cam_hole: np.ndarray | None, quality: float
    ) -> str:
        return self.fusion.on_observation(capture_time_s, found, t_cam_hole, quality)

    def request_stop(self, message: str, hard: bool = False) -> None:
        """Brake at the configured deceleration, then Stop = 1 (``hard``: Stop = 1 at once,
        for faults only; counted)."""
        if hard:
            self.counters.hard_stops += 1
            self.smoother.robot_stood_still()
        self.supervisor.request_stop(message, hard)

    def set_target(self, target: TargetConfig) -> None:
        """Drive to a new desired hole pose from the next cycle on (``fvs-rsi scan`` moves the
        camera from viewpoint to viewpoint this way); the supervisor's ramps still apply."""
        self.servo = FeatureServo(self._control, target)

    def hold_hole(self, t_base_hole: np.ndarray | None) -> None:
        """Servo on this fixed hole pose in BASE instead of the camera's estimate (None: the
        camera's again). For a scan: the hole is localised once, then the camera visits
        viewpoints from which it may not see it. ValueError for a non-finite pose."""
        if t_base_hole is not None:
            t_base_hole = np.array(t_base_hole, dtype=float)
            if t_base_hole.shape != (4, 4) or not np.all(np.isfinite(t_base_hole)):
                raise ValueError("the held hole pose must be a finite 4x4 transform")
        self._held_hole = t_base_hole

    def on_datagram(self, data: bytes, now_s: float) -> Reply | None:
        try:
            ipoc, rist, delay = parse_rob_cycle(data, self._max_datagram)
        except ProtocolError as err:
            # Junk neither starts an RSI session nor keeps one alive (see _note_packet).
            if err.ipoc is None and err.candidates:
                # Ambiguous: answerable only if exactly one candidate is the robot's next IPOC.
                own = {c for c in err.candidates if self.session.plausible_next(c, now_s)}
                err.ipoc = own.pop() if len(own) == 1 else None
            kind = self.session.on_parse_error(err, now_s)
            if err.ipoc is None:
                self.counters.unanswerable += 1
                return None
            if kind is CycleKind.NEW and not self.session.restarted:
                # The robot's next cycle, unreadable: a doubt like an implausible RIst, so the
                # step ramps down on the last plausible pose. (An IPOC from another sequence is
                # junk from elsewhere, not the robot's cycle: answered zero, ignored there.)
                return self._cycle(err.ipoc, None, now_s, f"unreadable packet: {err}", False, False)
            return self._zero_reply(err.ipoc, False, False)
        started = self._note_packet(now_s)
        missed_before = self.session.missed
        last_delay = self.session.last_delay
        kind = self.session.on_cycle(ipoc, delay, now_s)
        if kind is CycleKind.NEW:
            self._discount_late_answer(last_delay, delay, self.session.missed - missed_before)
        missed = self.session.robot_missed_answers
        if missed:
            # The robot missed answers (its Delay D rose, or its packets never came): with
            # HOLDON = 0 it applied nothing in those cycles and stands still.
            self._stood_still()
        if kind is not CycleKind.NEW:  # a duplicate, a stale or a jumped IPOC: nothing new
            return self._zero_reply(ipoc, started, missed)
        return self._cycle(ipoc, rist, now_s, None, started, missed)

    def _discount_late_answer(self, d_before: int | None, d_now: int | None, gap: int) -> None:
        """The POSCORR mirror follows what the robot applied: the robot's Delay D says whether
        the answer to its previous packet came in time. With ``gap`` packets lost in between
        (cycles the robot was late in anyway, no answer sent), that answer was late iff D rose
        by more than the gap — in the consecutive count (D restarts at 0 when answered) D itself
        exceeds the gap then, in the cumulative count its rise does; both must hold, so an
        answer the robot applied is never taken out (the mirror may over-count, which stops
        early, never under-count). Late includes lost answers and answers sent after the
        deadline (a stalled service). Without Delay in the robot's SEND list the mirror counts
        every answer sent: conservative."""
        if d_before is None or d_now is None or self._acc_before is None:
            return
        if d_now > gap and d_now - d_before > gap:
            self._acc = self._acc_before
            self.counters.discounted += 1
        self._acc_before = None

    def _stood_still(self) -> None:
        self.supervisor.robot_stood_still()
        self.smoother.robot_stood_still()

    def _note_packet(self, now_s: float) -> bool:
        """A well-formed robot packet: the first one, or one after a silence longer than
        SESSION_GAP_S, opens a new RSI session (True)."""
        last, self._last_packet_s = self._last_packet_s, now_s
        if last is None:
            self.counters.sessions += 1
            return True
        if now_s - last > SESSION_GAP_S:
            self._new_session()
            if self.insertion is not None:
                self.insertion = self.insertion.session_restarted(now_s)
            return True
        return False

    # -- one new cycle ------------------------------------------------------------------------
    def _cycle(
        self,
        ipoc: str,
        rist: Pose6 | None,
        now_s: float,
        doubt: str | None,
        started: bool,
        missed: bool,
    ) -> Reply:
        """One new robot cycle; ``rist`` None (an IPOC-only or unreadable packet) or
        ``doubt`` set: the step ramps down on the last plausible pose."""
        tcp, rist_doubt = self._plausible_pose(rist, now_s)
        rist_doubt = doubt or rist_doubt
        if tcp is None:  # no plausible pose yet: nothing to steer from
            self._stood_still()
            return self._zero_reply(ipoc, started, missed)
        # This cycle's F and ℓ, and the camera's pose T_base_cam = T_base_tcp·T_tcp_cam. In BASE
        # F = R_tcp·R_M and ℓ = R_tcp·t_M are that product's rotation and lever arm: one product
        # serves the conversion, fusion and the new-hole gate (the floats rot3.compose gives).
        self._korr_frame = f_l = correction_frame(
            tcp[0], self._r_tcp_cam, self._lever_tcp, self._frame
        )
        if self._frame == "base":
            (r_base_cam, lever), p = f_l, tcp[1]
            base_cam = (r_base_cam, (lever[0] + p[0], lever[1] + p[1], lever[2] + p[2]))
        else:
            base_cam = rot3.compose(tcp, self._mount)
        fused = self.fusion.current(now_s, None, base_cam)
        # 4x4s only off the common path (a held hole, the insertion).
        if self._held_hole is not None:
            held = invert(np.array(rot3.transform_rows(*tcp)) @ self._t_tcp_cam) @ self._held_hole
            fused = FusedPose.of_matrix(held, None, None)
        if self.insertion is not None:  # issue 16: blind travel, the task's faults
            t_base_cam = np.array(rot3.transform_rows(*tcp)) @ self._t_tcp_cam
            fused = self.insertion.see(now_s, fused, t_base_cam)
        self.last_vision_age_s = fused.age_s
        error: tuple[float, ...] = ()
        error_norm = None
        dp = drot = None
        doubt = rist_doubt or fused.doubt
        cam_hole = fused.cam_hole
        if cam_hole is not None:
            seen = self.new_hole.new_holes
            # Fused in BASE, T_base_hole is the estimate itself (T_base_cam·T_cam_hole gives it
            # back to rounding); the held hole and camera fusion compose it.
            t_base_hole = fused.base_hole or rot3.compose(base_cam, cam_hole)
            hole_doubt = self.new_hole.check(t_base_hole, self.smoother.at_rest)
            self.counters.new_holes += self.new_hole.new_holes - seen
            if self.insertion is None:
                step = self.servo.step(None, cam_hole)
            else:  # issue 16: the goal moves along the hole axis
                step, hole_doubt = self.insertion.step(
                    self.servo,
                    now_s,
                    np.array(rot3.transform_rows(*cam_hole)),
                    doubt,
                    hole_doubt,
                    self.path_inside_envelope,
                )
            error = step.error
            if step.problem is None:
                # sum()'s float order written out (0.0 + each square in turn): the same float
                e1, e2, e3, e4, e5 = error
                squares = e1 * e1 + e2 * e2 + e3 * e3 + e4 * e4 + e5 * e5
                error_norm = self.last_error_norm = math.sqrt(squares)
            dp, drot = step.dp, step.drot
            doubt = doubt or step.problem or hole_doubt
        decision = self.supervisor.decide(dp, drot, doubt)
        korr = self._smooth_to_wire(decision.dp, decision.drot, decision.stop)
        if korr is not _ZERO_KORR:
            acc_t = self._applied(self._acc, korr)
            acc_deg, drift_deg = self._turn_bound(acc_t)
            if not self._braked_inside_envelope(acc_t, acc_deg, korr):
                # Brake now: the braking distance from this step no longer fits; the one from
                # the last step was reserved a cycle ago.
                self.counters.envelope_stops += 1
                self.supervisor.request_stop("POSCORR envelope reached: correction stopped")
                smoother = self.smoother
                smoother.last_dp_m, smoother.last_drot_rad = self._sent_dp, self._sent_drot
                self.supervisor.sent(self._sent_dp, self._sent_drot)
                decision = self.supervisor.decide(None, None, None)
                korr = self._smooth_to_wire(decision.dp, decision.drot, decision.stop)
                acc_t = self._applied(self._acc, korr)
                acc_deg, drift_deg = rot3.angle_deg(acc_t[0]), 0.0
            max_deg = self._max_rot_deg
            # (the bound within the limit proves the angle is; above it, the angle decides)
            if self._inside_box(acc_t[1]) and (
                acc_deg <= max_deg or (acc_deg := rot3.angle_deg(acc_t[0])) <= max_deg
            ):
                self._acc_before, self._acc = self._acc, acc_t
                self._acc_turn = (acc_t, acc_deg, drift_deg)
            else:  # the reserve did not hold (the step turned): refuse the step outright
                korr = self._hard_fault("POSCORR envelope exceeded while braking")
                decision = self.supervisor.decide(None, None, None)
        if korr is _ZERO_KORR:
            self._acc_before = None  # nothing to take back if the robot misses this one
        self._sent_dp, self._sent_drot = self.smoother.last_dp_m, self.smoother.last_drot_rad
        self.supervisor.sent(self._sent_dp, self._sent_drot)
        self.counters.cycles += 1
        estr = decision.message
        if self.insertion is not None:
            estr = self.insertion.estr(estr)
        payload = sen_bytes(ipoc, korr, estr, decision.stop, self._extra, self._sentype)
        if self._records is not None:
            # The pose steered from: RIst, or the last plausible one instead.
            used = rist if rist is not None and not rist_doubt else None
            self._records.append(
                CycleRecord(
                    now_s,
                    ipoc,
                    used or _wire_pose(tcp),
                    error,
                    korr,
                    fused.age_s,
                    self.supervisor.state.value,
                    fused.t_cam_hole,
                )
            )
        event = self._event(EventKind.CYCLE, error_norm, started, missed, decision.stop)
        return Reply(payload, tcp, event)

    def _event(
        self, kind: EventKind, error_norm: float | None, started: bool, missed: bool, stop: bool
    ) -> CycleEvent:
        sup = self.supervisor
        return CycleEvent(kind, error_norm, sup.state, sup.reason, started, missed, stop)

    def _plausible_pose(self, r: Pose6 | None, now_s: float) -> tuple[rot3.Pose | None, str | None]:
        """The TCP pose to steer from this cycle, as floats (metres): RIst (X Y Z mm, A B C
        deg) if plausible (and then into the pose history), else the last plausible one with
        the doubt (counted)."""
        gate = self.rist_gate
        if r is None:
            return gate.last_pose, "no RIst in this packet"
        x_mm, y_mm, z_mm, a_deg, b_deg, c_deg = r
        # pose_to_matrix's floats
        pose = (rot3.from_abc_deg(a_deg, b_deg, c_deg), (x_mm * 1e-3, y_mm * 1e-3, z_mm * 1e-3))
        anchored = gate.reanchored
        why = gate.check(now_s, None, pose)
        if why is not None:
            self.counters.implausible_rist += 1
            return gate.last_pose, why
        if self.rist_gate.reanchored != anchored:
            # The robot is really elsewhere: camera frames taken before the jump are placed
            # with poses that no longer interpolate, so they start over.
            self.fusion.reset()
            self.new_hole.reset()
        self.fusion.history.add_pose(now_s, pose)
        return pose, None

    def _smooth_to_wire(self, dp_m: Vec3, drot_rad: Vec3, stop: bool) -> Pose6:
        """The supervised step fitted into the limits, smoothed, as the RKorr that is sent
        (converted with this cycle's _korr_frame)."""
        if stop:
            self.smoother.robot_stood_still()
            self._wire_rest = [0.0] * 6
            return _ZERO_KORR
        fitted = self._fit(dp_m, drot_rad)
        if fitted is None:
            return self._hard_fault("the step could not be fitted into the limits")
        korr = self._to_wire(*self.smoother.step(*fitted))
        if korr is None:
            return self._hard_fault("the last check refused the step")
        return korr

    def _hard_fault(self, why: str) -> Pose6:
        self.counters.vetoed += 1
        self._wire_rest = [0.0] * 6
        self.request_stop(f"internal fault: {why}", hard=True)
        return _ZERO_KORR

    def _rkorr(self, dp: Vec3, drot: Vec3, scale: float) -> tuple[float, ...]:
        """The camera step (floats) times ``scale`` as RKorr X Y Z mm, A B C deg, unrounded."""
        to_frame, lever = self._korr_frame
        if scale != 1.0:  # (v·1.0 is v, bit for bit: the common case skips the products)
            dp = (dp[0] * scale, dp[1] * scale, dp[2] * scale)
            drot = (drot[0] * scale, drot[1] * scale, drot[2] * scale)
        dxyz, dabc = step_to_rkorr(dp, drot, to_frame, lever)
        return (*dxyz, *dabc)

    def _fit(self, dp: Vec3, drot: Vec3) -> tuple[Vec3, Vec3] | None:
        """The step scaled (direction kept) until camera and TCP fit within _FIT of v_max·τ
        and w_max·τ, unrounded; None if it cannot be (non-finite)."""
        self._fitted = None
        if not (any(dp) or any(drot)):
            return _ZERO3, _ZERO3
        # The camera's motion at scale 1: |t| (mm) and |ω| (rad), see _fit_bound.
        t_mm = math.hypot(dp[0], dp[1], dp[2]) * 1e3
        w_rad = math.hypot(drot[0], drot[1], drot[2])
        scale = 1.0
        # The TCP moves |t + (I − R_Δ)·ℓ| ≤ |t| + 2·sin(θ/2)·|ℓ| ≤ |t| + θ·|ℓ|: within both
        # limits the step fits (or nearly: the loop tells), and nothing is predicted.
        if t_mm + w_rad * self._lever_mm > self._fit_mm or w_rad > self._fit_rad:
            scale = self._first_scale(dp, drot, t_mm, w_rad)
        for _ in range(4):
            values = self._rkorr(dp, drot, scale)
            worst = self._fit_bound(values, t_mm * scale, w_rad * scale)
            if not worst <= _FIT:  # (NaN too) the bound cannot tell: the exact motion
                worst = self._worst(values)[0]
            if worst <= _FIT:
                if scale != 1.0:
                    dp = (dp[0] * scale, dp[1] * scale, dp[2] * scale)
                    drot = (drot[0] * scale, drot[1] * scale, drot[2] * scale)
                self._fitted = (dp, drot, values)
                return dp, drot
            if not math.isfinite(worst):
                return None
            scale *= _FIT * 0.999 / worst
        return None

    def _first_scale(self, dp: Vec3, drot: Vec3, t_mm: float, theta: float) -> float:
        """The scale _fit tries first for a step that may be over the fit (``t_mm``: |dp| in
        mm, ``theta``: |drot|): 1, or where it surely is (capped at v_max·τ, the linear phase
        of the approach), the scale the exact test would take after converting the step at 1
        (_FIT·0.999 over its worst motion), without that conversion.

        The worst motion is predicted as _worst gives it, to rounding: the camera moves |t| and
        turns |ω| (see _fit_bound), the TCP moves Δp = F·t + (I − R_Δ)·ℓ with R_Δ = Rot(φ),
        φ = F·ω, θ = |φ| = |ω|, k = φ/θ, and by Rodrigues on the vector
        (I − R_Δ)·ℓ = (1 − cos θ)·(ℓ − k·(k·ℓ)) − sin θ·(k × ℓ): the matrix, its A B C and
        R(A, B, C) are not built. That differs from the exact worst by the float order only
        (some 1e-15·(1 + |ℓ|) mm of 0.2 mm, 1e-16 rad of 7e-4: below 1e-11 of it; the Euler
        round trip's 1e-16 is in the same range), so it is taken only where it is over _FIT by
        1e-9: there the exact worst is over _FIT too, and the scales differ by some 1e-12, which
        moves the answer by 1e-13 mm / 1e-13°, a wire digit only at a half-way value (within
        1e-13 of it). The fit itself is still tested on the step converted at this scale, and
        the last check on the wire values stays exact (tests/service/test_core_bounds.py)."""
        (f00, f01, f02, f10, f11, f12, f20, f21, f22), (lx, ly, lz) = self._korr_frame
        wx, wy, wz = drot
        tx, ty, tz = dp
        ftx = f00 * tx + f01 * ty + f02 * tz
        fty = f10 * tx + f11 * ty + f12 * tz
        ftz = f20 * tx + f21 * ty + f22 * tz
        if theta > 0.0:
            kx = (f00 * wx + f01 * wy + f02 * wz) / theta
            ky = (f10 * wx + f11 * wy + f12 * wz) / theta
            kz = (f20 * wx + f21 * wy + f22 * wz) / theta
            s, v = math.sin(theta), 2.0 * math.sin(0.5 * theta) ** 2
            kl = kx * lx + ky * ly + kz * lz
            ftx += v * (lx - kx * kl) - s * (ky * lz - kz * ly)
            fty += v * (ly - ky * kl) - s * (kz * lx - kx * lz)
            ftz += v * (lz - kz * kl) - s * (kx * ly - ky * lx)
        moved_mm = max(t_mm, math.hypot(ftx, fty, ftz) * 1e3)
        worst = max(moved_mm / self._max_step_mm, theta * _DEG_PER_RAD / self._max_step_deg)
        if worst > _FIT * (1.0 + 1e-9) and math.isfinite(worst):
            return _FIT * 0.999 / worst
        return 1.0

    def _fit_bound(self, values: tuple[float, ...], t_mm: float, w_rad: float) -> float:
        """An upper bound on ``_worst(values)[0]`` for ``values = _rkorr(dp, drot, scale)``,
        ``t_mm`` = |scale·dp| in mm and ``w_rad`` = |scale·drot|, without building R(A, B,
        C): where it is within _FIT the exact value is too, so _fit takes the step as the exact
        test would (the last check, on the wire values, is exact).

        Why it holds: with t = scale·dp and ω = scale·drot, step_to_rkorr gives Δp = F·t + ℓ −
        R_Δ·ℓ and A B C read off R_Δ = Rot(F·ω); _camera_motion moves the camera by Δp +
        (R(A, B, C) − I)·ℓ = F·t + (R(A, B, C) − R_Δ)·ℓ, and R(A, B, C) is R_Δ to the Euler
        round trip's rounding (rot3: the matrix comes back to a few 1e-16). F is a rotation, so
        the camera moves |t| to rounding; its turn is angle(R_Δ) ≤ |F·ω| = |ω|. The terms are
        formed in floats no larger than |t| + 2·|ℓ|, so the rounding is some 1e-15·(1 + |ℓ|)
        metres and 1e-15 rad: the slack below (1e-6·(1 + |ℓ|) mm, 1e-9°) is 10⁵ times that
        (tests/service/test_core_bounds.py checks the bound against the exact value). The TCP
        moves |Δp|, computed as _worst computes it."""
        camera_mm = t_mm + self._fit_slack_mm
        moved_mm = max(camera_mm, math.hypot(values[0], values[1], values[2]))
        return max(moved_mm / self._max_step_mm, (w_rad * _DEG_PER_RAD + 1e-9) / self._max_step_deg)

    def _worst(self, korr: tuple[float, ...]) -> tuple[float, float, float]:
        """The largest of camera, TCP and rotation motion of ``korr`` (X Y Z mm, A B C deg) over
        its limit; and the larger translation (mm) and the rotation (deg) themselves."""
        camera_mm, step_deg = self._camera_motion(korr)
        moved_mm = max(camera_mm, math.hypot(korr[0], korr[1], korr[2]))
        worst = max(moved_mm / self._max_step_mm, step_deg / self._max_step_deg)
        return worst, moved_mm, step_deg

    def _turn_bound(self, acc_t: rot3.Pose) -> tuple[float, float]:
        """An upper bound (deg) on the angle of ``acc_t``, _acc after this cycle's RKorr, and
        how far above that angle it may be; the exact angle where the bound has drifted 0.01°.

        The angle of a product is at most the sum of the angles (a rotation's angle is a
        distance on SO(3)), so _acc's angle grows by at most the RKorr's own, which the last
        check computed (_korr_deg), plus 1e-9° for the floats (the angles' rounding is some
        1e-13°). The bound stands in for the angle only where it is within a limit (then the
        angle is too: the same decision); it adds up every turn, also those that come back,
        so it is taken fresh from the matrix once it may be 0.01° above the angle, and where it
        is not known for this _acc (a discounted answer, a new session)."""
        acc, bound_deg, drift_deg = self._acc_turn
        step_deg = self._korr_deg + 1e-9
        if acc is self._acc and drift_deg + step_deg <= 0.01:
            return bound_deg + step_deg, drift_deg + step_deg
        return rot3.angle_deg(acc_t[0]), 0.0

    def _braked_inside_envelope(self, acc_t: rot3.Pose, acc_deg: float, korr: Pose6) -> bool:
        """Whether the accumulated correction stays inside the envelope if the ramps brake from
        this step on (``acc_t``: after it; ``acc_deg``: its angle, or an upper bound on it).
        The step shrinks by decel·τ² a cycle, so its n = |step|/(decel·τ²) more cycles travel
        about (n + 1)/2 steps more (small rotations add up linearly): the end is ``acc_t`` after
        the increment k·korr, k = (n + 1)/2.

        Its position is computed as apply_correction computes it. Its rotation, R(k·A, k·B,
        k·C) applied to acc_t's, is turned from the identity by at most acc_deg + k·(|A| + |B|
        + |C|) (a rotation's angle is a distance on SO(3): the angle of a product is at most
        the sum of the angles, and Rz(A)·Ry(B)·Rx(C) turns by at most |A| + |B| + |C|). Where
        that is inside with 1e-4° to spare (the float matrices' rounding, even summed over 10⁸
        cycles of the mirror, is some 1e-6°), the exact angle is inside too and is not built."""
        k = (self.smoother.brake_cycles() + 1) / 2
        x, y, z, a, b, c = korr
        x, y, z, a, b, c = x * k, y * k, z * k, a * k, b * k, c * k
        rot, p = acc_t
        dp = (x * 1e-3, y * 1e-3, z * 1e-3)
        if self._frame == "tool":
            dp = rot3.rotate(rot, dp)
        if not self._inside_box((p[0] + dp[0], p[1] + dp[1], p[2] + dp[2])):
            return False
        if acc_deg + abs(a) + abs(b) + abs(c) + 1e-4 <= self._max_rot_deg:
            return True
        return self._inside_envelope(self._applied(acc_t, (x, y, z, a, b, c)))

    def _to_wire(self, dp: Vec3, drot: Vec3) -> Pose6 | None:
        """The supervised camera step as the RKorr that is sent, or zero if it fails the check.

        Both the camera (the frame the servo and its limiter work in) and the TCP that RIst
        reports (the flange, unless the robot has the camera as its tool) must stay within
        v_max·τ and w_max·τ. With a camera mounted off the TCP a rotation swings one of them
        further than the other; then the whole step is scaled down (direction kept) until both
        fit, as sent on the wire. None when it cannot be (non-finite): a hard fault.
        """
        fitted, self._fitted = self._fitted, None
        if not (any(dp) or any(drot)):
            self._wire_rest = [0.0] * 6  # holding still: nothing left over is owed
            return _ZERO_KORR
        scale = 1.0
        for _ in range(3):
            if scale == 1.0 and fitted is not None and fitted[0] is dp and fitted[1] is drot:
                values = fitted[2]  # the smoother let the fitted step through: same conversion
            else:
                values = self._rkorr(dp, drot, scale)
            wanted = tuple(map(operator.add, values, self._wire_rest))
            rounded = on_wire_grid(wanted)
            worst, moved_mm, step_deg = self._worst(rounded)
            if worst <= 1.0:
                counters = self.counters
                counters.max_step_mm = max(counters.max_step_mm, moved_mm)
                counters.max_step_deg = max(counters.max_step_deg, step_deg)
                self._korr_deg = step_deg
                self._wire_rest = list(map(operator.sub, wanted, rounded))
                return rounded
            if not math.isfinite(worst):
                break
            scale *= 0.999 / worst  # 0.1 % under the limit leaves room for the wire's rounding
        return None

    def _camera_motion(self, korr: tuple[float, ...]) -> tuple[float, float]:
        """How far (mm) and how much (deg) the camera moves if the robot applies ``korr``
        (X Y Z mm, A B C deg).

        Straight from the robot's correction semantics (rkorr.py), not from the conversion that
        produced ``korr``: the camera sits at lever ℓ from the TCP (ℓ = R_tcp·t_M in BASE, t_M in
        TOOL, both in the correction frame); the TCP moves by Δp and turns by R_Δ about itself,
        so the camera moves by Δp + (R_Δ − I)·ℓ and turns by the angle of R_Δ (a rotation's
        angle is the same seen from any frame).
        """
        x_mm, y_mm, z_mm, a_deg, b_deg, c_deg = korr
        if not math.isfinite(x_mm + y_mm + z_mm + a_deg + b_deg + c_deg) and not all(
            math.isfinite(v) for v in korr
        ):
            return math.inf, math.inf
        r_delta = self._increment_rot(korr)
        lever = self._korr_frame[1]
        sx, sy, sz = rot3.rotate(r_delta, lever)
        lx, ly, lz = lever
        moved = (x_mm * 1e-3 + sx - lx, y_mm * 1e-3 + sy - ly, z_mm * 1e-3 + sz - lz)
        return math.hypot(*moved) * 1e3, rot3.angle_deg(r_delta)

    def _increment_rot(self, korr: tuple[float, ...]) -> Rot:
        """R(A, B, C) of ``korr``, built once: the last check builds it for the RKorr it passes
        and the envelope's mirror applies that same tuple."""
        if korr is self._last_increment[0]:
            return self._last_increment[1]
        r = rot3.from_abc_deg(korr[3], korr[4], korr[5])
        self._last_increment = (korr, r)
        return r

    def _applied(self, acc: rot3.Pose, korr: tuple[float, ...]) -> rot3.Pose:
        """``acc`` after the robot applies ``korr`` (X Y Z mm, A B C deg)."""
        x, y, z = korr[0], korr[1], korr[2]
        return apply_increment(
            acc[0], acc[1], (x * 1e-3, y * 1e-3, z * 1e-3), self._increment_rot(korr), self._frame
        )

    def path_inside_envelope(self, dp_cam_m: np.ndarray) -> bool:
        """Whether a straight camera move by ``dp_cam_m`` (current camera frame, metres, no
        turn) from this cycle's TCP pose and the correction summed so far ends inside the
        POSCORR envelope (a box: a straight path inside it iff its ends are; issue 16 plans the
        insertion with it). Converted with this cycle's F and ℓ (_korr_frame), the floats
        camera_step_to_rkorr gives from the TCP pose as a 4x4, without building it."""
        x, y, z = np.asarray(dp_cam_m, dtype=float).tolist()
        to_frame, lever = self._korr_frame
        dxyz_mm, dabc_deg = step_to_rkorr((x, y, z), _ZERO3, to_frame, lever)
        return self._inside_envelope(self._applied(self._acc, (*dxyz_mm, *dabc_deg)))

    def _inside_envelope(self, acc: rot3.Pose) -> bool:
        return self._inside_box(acc[1]) and rot3.angle_deg(acc[0]) <= self._max_rot_deg

    def _inside_box(self, p: Vec3) -> bool:
        """The position part of the envelope (metres, BASE)."""
        (lx, ly, lz), (ux, uy, uz), (x, y, z) = self._lower_m, self._upper_m, p
        return lx <= x <= ux and ly <= y <= uy and lz <= z <= uz

    @property
    def _acc_t(self) -> np.ndarray:
        """The accumulated correction as a 4x4 (metres), for inspection."""
        return np.array(rot3.transform_rows(*self._acc))

    def _zero_reply(self, ipoc: str, started: bool, missed: bool) -> Reply:
        self.counters.zero_answers += 1
        stop = self.supervisor.sending_stop
        estr = self.supervisor.reason if stop else None
        payload = sen_bytes(ipoc, _ZERO_KORR, estr, stop, self._extra, self._sentype)
        return Reply(payload, None, self._event(EventKind.ZERO, None, started, missed, stop))

    def _new_session(self) -> None:
        self.counters.sessions += 1
        self.supervisor.reset()
        self.servo.reset()
        self._acc = _REST
        self._acc_before = None
        self._wire_rest = [0.0] * 6
        self.session.new_sequence()
        self.fusion.history.clear()
        self.smoother.robot_stood_still()
        self._sent_dp = self._sent_drot = _ZERO3
        self.rist_gate.reset()
        self.new_hole.reset()

    # -- what callers may read ------------------------------------------------------------------
    @property
    def last_packet_s(self) -> float | None:
        """When the last well-formed robot packet came (it opens or keeps a session)."""
        return self._last_packet_s

    @property
    def state(self) -> State:
        return self.supervisor.state

    @property
    def reason(self) -> str | None:
        """Why the supervisor is not tracking (None while it is)."""
        return self.supervisor.reason

    @property
    def records(self) -> RecordSink | None:
        return self._records

    @property
    def session_counters(self) -> SessionCounters:
        return self.session.counters

    @property
    def vision_counts(self) -> dict[str, int]:
        """Observations by what fusion made of them (accepted, low_quality, outlier, ...)."""
        return dict(self.fusion.counts)


def on_wire_grid(values: tuple[float, ...]) -> Pose6:
    """``round(v, 4)`` of each of the six values, the very same floats (see _on_grid)."""
    x, y, z, a, b, c = values
    return (_on_grid(x), _on_grid(y), _on_grid(z), _on_grid(a), _on_grid(b), _on_grid(c))


def _on_grid(v: float) -> float:
    """``round(v, 4)``, the very same float, mostly without round's two decimal-string
    conversions (half a microsecond each, six a cycle) and without an int.

    round(v, 4) is the double nearest to n·10⁻⁴, n the exact value of v·10⁴ rounded half-even
    (CPython: correctly rounded dtoa, then strtod). n / 1e4 is the double nearest to n·10⁻⁴ too
    (n and 1e4 are exact, IEEE division rounds correctly; no tie between two doubles, as
    n·10⁻⁴ has at most 53 significant bits where it is dyadic). So only n can differ, and
    round(y), y = fl(v·1e4), is n unless a half-integer lies between y and the exact v·10⁴,
    which are within half an ulp of y (< 1e-9 for |y| < 1e7): where |y − round(y)| < 0.5 −
    1e-6 it is n. round(y) itself is (y + 1.5·2⁵²) − 1.5·2⁵² in floats: the sum lies in
    [2⁵², 2⁵³), where the doubles are the integers, so IEEE's round-to-nearest-even makes it
    the integer nearest to y, ties to even, as round's (1.5·2⁵² is even), and the difference is
    exact; float(round(y)) without building the int. A zero keeps v's sign, as round's does.
    Near-ties, large and non-finite values take round itself (tests/service/test_core_bounds.py:
    bit for bit, ties included)."""
    y = v * _WIRE_SCALE
    if -1e7 < y < 1e7:
        n = (y + _ROUNDER) - _ROUNDER
        if -0.499999 < y - n < 0.499999:  # |y − n| < 0.5 − 1e-6, without abs()'s call
            return n / _WIRE_SCALE if n else _copysign(0.0, v)
    return round(v, _WIRE_DECIMALS)


def _wire_pose(tcp: rot3.Pose) -> tuple[float, float, float, float, float, float]:
    """T_base_tcp (floats, metres) as RIst's X Y Z mm, A B C deg."""
    x, y, z, a, b, c = matrix_to_pose(np.array(rot3.transform_rows(*tcp)))
    return (x * 1e3, y * 1e3, z * 1e3, a, b, c)
