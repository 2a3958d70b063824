"""The service's per-packet work, sans I/O: bytes and a time in, the answer's bytes out.

This is what ``datagram_received`` calls inline, once per robot packet (every 4 ms):

    parse <Rob> → IPOC bookkeeping → RIst into the pose history → fused T_cam_hole →
    FeatureServo step → supervisor (trust, ramps, stop) → camera step as RKorr (BASE/TOOL) →
    POSCORR envelope → last check (finite, ≤ v_max·τ / w_max·τ as sent) → <Sen> bytes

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
from dataclasses import dataclass

import numpy as np

from fvs_rsi.config import (
    CameraConfig,
    ControlConfig,
    RsiConfig,
    SafetyConfig,
    Settings,
    TargetConfig,
    VisionConfig,
)
from fvs_rsi.control.correction import camera_step_to_rkorr
from fvs_rsi.control.fusion import FusedPose, Fusion
from fvs_rsi.control.rkorr import apply_relative_correction
from fvs_rsi.control.servo import FeatureServo
from fvs_rsi.control.supervisor import State, Supervisor
from fvs_rsi.pose import abc_to_matrix, invert, pose_to_matrix, rotation_angle_deg
from fvs_rsi.protocol.errors import ProtocolError
from fvs_rsi.protocol.messages import CartesianPose, RobotFrame, SensorAnswer
from fvs_rsi.protocol.rob import parse_rob
from fvs_rsi.protocol.sen import build_sen
from fvs_rsi.protocol.session import CycleKind, RsiSession, SessionCounters
from fvs_rsi.service.events import CycleEvent, CycleRecord, EventKind, RecordSink, Reply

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

_ZERO_KORR = CartesianPose(0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@dataclass(slots=True)
class CoreCounters:
    cycles: int = 0  # new robot cycles answered with a supervised correction
    zero_answers: int = 0  # duplicates, stale, malformed-with-IPOC, IPOC-only
    unanswerable: int = 0  # malformed and no IPOC to answer with
    vetoed: int = 0  # steps the last check refused (sent as zero instead)
    sessions: int = 0
    envelope_stops: int = 0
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
        self._t_tcp_cam = pose_to_matrix(m.x, m.y, m.z, m.a, m.b, m.c)
        self._lever_tcp = self._t_tcp_cam[:3, 3].copy()  # camera origin in the TCP frame, m
        self._max_step_m = ctl.v_max * ctl.cycle_s
        self._max_step_deg = ctl.w_max * ctl.cycle_s
        lim = rsi.poscorr
        self._lower_m = lim.lower_m
        self._upper_m = lim.upper_m
        self._max_rot_deg = lim.max_rot_deg
        self.fusion = Fusion(
            v.fusion, self._t_tcp_cam, v.max_age_s, v.min_quality, v.max_jump_m, v.max_jump_deg
        )
        self.servo = FeatureServo(ctl, target)
        self.supervisor = Supervisor(ctl.cycle_s, s.decel, s.alpha_decel, s.stop_cycles)
        self.session = RsiSession()
        self.counters = CoreCounters()
        # The correction summed since the session started, as the robot's POSCORR sums it.
        self._acc_t = np.eye(4)
        self._wire_rest = [0.0] * 6  # what the wire's grid left out of the last RKorr, mm/deg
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

    def request_stop(self, message: str) -> None:
        self.supervisor.request_stop(message)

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
            frame = parse_rob(data, self._max_datagram)
        except ProtocolError as err:
            # Junk neither starts an RSI session nor keeps one alive (see _note_packet).
            kind = self.session.on_parse_error(err)
            if err.ipoc is None:
                self.counters.unanswerable += 1
                return None
            if kind is CycleKind.NEW and not self.session.restarted:
                # The robot's next cycle, answered with zero: it stands still in it. (An IPOC
                # from another sequence is junk from elsewhere, not the robot's cycle.)
                self.supervisor.robot_stood_still()
            return self._zero_reply(err.ipoc, False, False)
        started = self._note_packet(now_s)
        kind = self.session.on_frame(frame)
        missed = self.session.robot_missed_answers
        if missed:
            # The robot missed answers (its Delay D rose, or its packets never came): with
            # HOLDON = 0 it applied nothing in those cycles and stands still.
            self.supervisor.robot_stood_still()
        if kind is not CycleKind.NEW or frame.rist is None:
            if kind is CycleKind.NEW:
                self.supervisor.robot_stood_still()  # this cycle's answer is zero
            return self._zero_reply(frame.ipoc, started, missed)
        return self._cycle(frame, now_s, started, missed)

    def _note_packet(self, now_s: float) -> bool:
        """A well-formed robot packet: the first one, or one after a silence longer than
        SESSION_GAP_S, opens a new RSI session (True)."""
        last, self._last_packet_s = self._last_packet_s, now_s
        if last is None:
            self.counters.sessions += 1
            return True
        if now_s - last > SESSION_GAP_S:
            self._new_session()
            return True
        return False

    # -- one new cycle ------------------------------------------------------------------------
    def _cycle(self, frame: RobotFrame, now_s: float, started: bool, missed: bool) -> Reply:
        r = frame.rist
        assert r is not None
        t_base_tcp = pose_to_matrix(
            r.x_mm * 1e-3, r.y_mm * 1e-3, r.z_mm * 1e-3, r.a_deg, r.b_deg, r.c_deg
        )
        self.fusion.history.add(now_s, t_base_tcp)
        fused = self.fusion.current(now_s, t_base_tcp)
        if self._held_hole is not None:
            fused = FusedPose(invert(t_base_tcp @ self._t_tcp_cam) @ self._held_hole, None, None)
        self.last_vision_age_s = fused.age_s
        error: tuple[float, ...] = ()
        error_norm = None
        dp = drot = None
        doubt = fused.doubt
        if fused.t_cam_hole is not None:
            step = self.servo.step(fused.t_cam_hole)
            error = step.error
            if step.problem is None:
                error_norm = self.last_error_norm = math.sqrt(sum(e * e for e in error))
            dp, drot = step.dp_m, step.drot_rad
            doubt = doubt or step.problem
        decision = self.supervisor.decide(dp, drot, doubt)
        korr = _ZERO_KORR
        if not decision.stop:
            korr = self._to_wire(decision.dp_m, decision.drot_rad, t_base_tcp)
        if korr is not _ZERO_KORR:
            acc_t = self._applied(self._acc_t, korr)
            if self._inside_envelope(acc_t):
                self._acc_t = acc_t
            else:
                self.counters.envelope_stops += 1
                self.supervisor.request_stop("POSCORR envelope reached: correction stopped")
                decision = self.supervisor.decide(None, None, None)
                korr = _ZERO_KORR
        self.counters.cycles += 1
        answer = SensorAnswer(
            ipoc=frame.ipoc,
            rkorr=korr,
            estr=decision.message,
            stop=decision.stop,
            extra=self._extra,
            sen_type=self._sentype,
        )
        if self._records is not None:
            self._records.append(
                CycleRecord(
                    now_s,
                    frame.ipoc,
                    (r.x_mm, r.y_mm, r.z_mm, r.a_deg, r.b_deg, r.c_deg),
                    error,
                    (korr.x_mm, korr.y_mm, korr.z_mm, korr.a_deg, korr.b_deg, korr.c_deg),
                    fused.age_s,
                    self.supervisor.state.value,
                    fused.t_cam_hole,
                )
            )
        event = self._event(EventKind.CYCLE, error_norm, started, missed, decision.stop)
        return Reply(build_sen(answer, self._sentype), t_base_tcp, event)

    def _event(
        self, kind: EventKind, error_norm: float | None, started: bool, missed: bool, stop: bool
    ) -> CycleEvent:
        sup = self.supervisor
        return CycleEvent(kind, error_norm, sup.state, sup.reason, started, missed, stop)

    def _to_wire(
        self, dp_m: np.ndarray, drot_rad: np.ndarray, t_base_tcp: np.ndarray
    ) -> CartesianPose:
        """The supervised camera step as the RKorr that is sent, or zero if it fails the check.

        Both the camera (the frame the servo and its limiter work in) and the TCP that RIst
        reports (the flange, unless the robot has the camera as its tool) must stay within
        v_max·τ and w_max·τ. With a camera mounted off the TCP a rotation swings one of them
        further than the other; then the whole step is scaled down (direction kept) until both
        fit, as sent on the wire.
        """
        if not (dp_m.any() or drot_rad.any()):
            self._wire_rest = [0.0] * 6  # holding still: nothing left over is owed
            return _ZERO_KORR
        limit_mm = self._max_step_m * 1e3
        scale = 1.0
        for _ in range(3):
            dxyz_mm, dabc_deg = camera_step_to_rkorr(
                dp_m * scale, drot_rad * scale, t_base_tcp, self._t_tcp_cam, self._frame
            )
            wanted = [v + r for v, r in zip((*dxyz_mm, *dabc_deg), self._wire_rest, strict=True)]
            korr = CartesianPose(*(round(v, _WIRE_DECIMALS) for v in wanted))
            camera_mm, step_deg = self._camera_motion(korr, t_base_tcp)
            tcp_mm = math.hypot(korr.x_mm, korr.y_mm, korr.z_mm)
            worst = max(camera_mm / limit_mm, tcp_mm / limit_mm, step_deg / self._max_step_deg)
            if worst <= 1.0:
                c = self.counters
                c.max_step_mm = max(c.max_step_mm, camera_mm, tcp_mm)
                c.max_step_deg = max(c.max_step_deg, step_deg)
                self._wire_rest = [w - k for w, k in zip(wanted, korr.as_tuple(), strict=True)]
                return korr
            if not math.isfinite(worst):
                break
            scale *= 0.999 / worst  # 0.1 % under the limit leaves room for the wire's rounding
        self.counters.vetoed += 1
        self._wire_rest = [0.0] * 6
        return _ZERO_KORR

    def _camera_motion(self, korr: CartesianPose, t_base_tcp: np.ndarray) -> tuple[float, float]:
        """How far (mm) and how much (deg) the camera moves if the robot applies ``korr``.

        Straight from the robot's correction semantics (rkorr.py), not from the conversion that
        produced ``korr``: the camera sits at lever ℓ from the TCP (ℓ = R_tcp·t_M in BASE, t_M in
        TOOL, both in the correction frame); the TCP moves by Δp and turns by R_Δ about itself,
        so the camera moves by Δp + (R_Δ − I)·ℓ and turns by the angle of R_Δ (a rotation's
        angle is the same seen from any frame).
        """
        values = (korr.x_mm, korr.y_mm, korr.z_mm, korr.a_deg, korr.b_deg, korr.c_deg)
        if not all(math.isfinite(v) for v in values):
            return math.inf, math.inf
        r_delta = abc_to_matrix(korr.a_deg, korr.b_deg, korr.c_deg)
        lever = t_base_tcp[:3, :3] @ self._lever_tcp if self._frame == "base" else self._lever_tcp
        moved = np.array((korr.x_mm, korr.y_mm, korr.z_mm)) * 1e-3 + r_delta @ lever - lever
        return math.sqrt(float(moved @ moved)) * 1e3, rotation_angle_deg(r_delta)

    def _applied(self, t: np.ndarray, korr: CartesianPose) -> np.ndarray:
        return apply_relative_correction(
            t,
            (korr.x_mm * 1e-3, korr.y_mm * 1e-3, korr.z_mm * 1e-3),
            (korr.a_deg, korr.b_deg, korr.c_deg),
            self._frame,
        )

    def _inside_envelope(self, acc: np.ndarray) -> bool:
        for i in range(3):
            if not self._lower_m[i] <= acc[i, 3] <= self._upper_m[i]:
                return False
        return rotation_angle_deg(acc[:3, :3]) <= self._max_rot_deg

    def _zero_reply(self, ipoc: str, started: bool, missed: bool) -> Reply:
        self.counters.zero_answers += 1
        stop = self.supervisor.state in (State.STOPPING, State.STOPPED)
        answer = SensorAnswer(
            ipoc=ipoc,
            rkorr=_ZERO_KORR,
            estr=self.supervisor.reason if stop else None,
            stop=stop,
            extra=self._extra,
            sen_type=self._sentype,
        )
        event = self._event(EventKind.ZERO, None, started, missed, stop)
        return Reply(build_sen(answer, self._sentype), None, event)

    def _new_session(self) -> None:
        self.counters.sessions += 1
        self.supervisor.reset()
        self.servo.reset()
        self._acc_t = np.eye(4)
        self._wire_rest = [0.0] * 6
        self.session.new_sequence()
        self.fusion.history.clear()

    # -- what callers may read ------------------------------------------------------------------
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
