"""A pure closed loop for the motion-safety scenarios: the robot applies every answer exactly
(#RELATIVE), the camera sees the truth every 8th cycle with a 2-cycle latency, and hooks let a
scenario tamper with packets, move the hole or stop the service. The robot's camera step per
cycle is measured on the *true* poses, so what is checked is what the robot would do."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from fvs_rsi.config import Settings
from fvs_rsi.control.rkorr import apply_relative_correction
from fvs_rsi.pose import invert, matrix_to_pose, matrix_to_rotvec
from fvs_rsi.protocol.messages import CartesianPose, RobotFrame, SensorAnswer
from fvs_rsi.protocol.rob import build_rob
from fvs_rsi.protocol.sen import parse_sen
from fvs_rsi.service.core import ServiceCore
from sim import paper_scenario

CYCLE_S = 0.004
MOUNT = paper_scenario.mount_matrix()
HOLE = paper_scenario.hole_in_base()
# What the wire's 4 decimals (0.1 µm, 1e-4° per component, swung on the 80 mm mount) can add
# to the change of a camera step between two answers: twice a step's rounding.
WIRE_M = 1e-6
WIRE_RAD = math.radians(2e-4)


def rist_packet(ipoc: int, t_base_tcp: np.ndarray, **rist_override: float) -> bytes:
    x, y, z, a, b, c = matrix_to_pose(t_base_tcp)
    values = {"x_mm": x * 1e3, "y_mm": y * 1e3, "z_mm": z * 1e3, "a_deg": a, "b_deg": b}
    values["c_deg"] = c
    values.update(rist_override)
    return build_rob(RobotFrame(ipoc=str(ipoc), rist=CartesianPose(**values), delay=0))


@dataclass
class Loop:
    """Hooks, each called with the cycle number k: ``packets(k, ipoc, t)`` → the datagrams
    the robot sends in that cycle (none: lost), ``hole(k)`` → the hole in BASE the camera sees,
    ``before(k, core)`` → anything to do to the service before the cycle's packet."""

    settings: Settings
    packets: Callable[[int, int, np.ndarray], list[bytes]] | None = None
    hole: Callable[[int], np.ndarray] | None = None
    before: Callable[[int, ServiceCore], None] | None = None
    # Whether the camera sees the hole at this pose in its frame (None: always).
    visible: Callable[[int, np.ndarray], bool] | None = None
    core: ServiceCore = field(init=False)
    steps: list[np.ndarray] = field(default_factory=list)  # camera step (m, rad) per cycle
    applied: list[bool] = field(default_factory=list)  # the robot applied an answer
    answers: list[SensorAnswer] = field(default_factory=list)
    poses: list[np.ndarray] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.core = ServiceCore(self.settings)

    def run(self, cycles: int, start: np.ndarray | None = None) -> np.ndarray:
        t = paper_scenario.flange_start_matrix() if start is None else start
        history: dict[int, np.ndarray] = {}
        for k in range(cycles):
            now = k * CYCLE_S
            history[k] = t
            self.poses.append(t)
            if k % 8 == 0 and k >= 2:
                hole = HOLE if self.hole is None else self.hole(k)
                seen = invert(history[k - 2] @ MOUNT) @ hole
                if self.visible is None or self.visible(k, seen):
                    self.core.on_observation((k - 2) * CYCLE_S, True, seen, 0.95)
            if self.before is not None:
                self.before(k, self.core)
            ipoc = 1000 + 4 * k
            datagrams = [rist_packet(ipoc, t)] if self.packets is None else self.packets(k, ipoc, t)
            first: SensorAnswer | None = None
            for i, data in enumerate(datagrams):
                reply = self.core.on_datagram(data, now + i * 1e-5)
                if reply is None:
                    continue
                answer = parse_sen(reply.payload)
                if first is None and answer.ipoc == str(ipoc):
                    first = answer  # the robot takes the first answer to its own IPOC
            t_next = t
            if first is not None:
                self.answers.append(first)
                t_next = apply_relative_correction(
                    t,
                    np.array(first.rkorr.as_tuple()[:3]) * 1e-3,
                    first.rkorr.as_tuple()[3:],
                    self.settings.rsi.correction_frame,
                )
            rel = invert(t @ MOUNT) @ (t_next @ MOUNT)
            self.steps.append(np.concatenate((rel[:3, 3], matrix_to_rotvec(rel[:3, :3]))))
            self.applied.append(first is not None)
            t = t_next
        return t

    def max_change(self, from_cycle: int = 0) -> tuple[float, float]:
        """The largest change of the robot's camera step between consecutive cycles (m, rad)
        from ``from_cycle`` on: translation and rotation. A cycle the robot did not apply is a
        stop on the robot's side (HOLDON = 0); the step after it is judged against rest."""
        worst_m = worst_rad = 0.0
        prev = np.zeros(6)
        for k, (step, applied) in enumerate(zip(self.steps, self.applied, strict=True)):
            if applied and k >= from_cycle:
                d = step - prev
                worst_m = max(worst_m, float(np.linalg.norm(d[:3])))
                worst_rad = max(worst_rad, float(np.linalg.norm(d[3:])))
            prev = step
        return worst_m, worst_rad

    def assert_smooth(self) -> tuple[float, float]:
        s = self.settings
        tau = s.control.cycle_s
        dv_m = s.safety.decel * tau * tau
        dw_rad = math.radians(s.safety.alpha_decel) * tau * tau
        worst_m, worst_rad = self.max_change()
        assert worst_m <= dv_m + WIRE_M, f"the step changed by {worst_m * 1e6:.3f} µm"
        assert worst_rad <= dw_rad + WIRE_RAD, f"the step turned by {math.degrees(worst_rad)}°"
        speeds = [float(np.linalg.norm(v[:3])) for v in self.steps]
        assert max(speeds, default=0.0) <= s.control.v_max * tau + 1e-9
        return worst_m, worst_rad

    def speed_mm(self, k: int) -> float:
        return float(np.linalg.norm(self.steps[k][:3])) * 1e3
