"""What an emulator run reports (the --summary JSON), and the exit codes that go with it."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

from sim.rsi_robot import HaltKind

EXIT_OK = 0  # ran to the end, or the sensor sent Stop = 1
EXIT_USAGE = 2  # bad flags, unreadable file, unreachable start pose
EXIT_RSI_TIMEOUT = 3  # the ETHERNET Timeout budget ran out (KSS29002 RSITimeout)
EXIT_MOTION_FAULT = 4  # an axis limit / axis speed / TCP speed / POSCORRMON / reach fault

_EXIT_BY_HALT: dict[HaltKind | None, int] = {
    None: EXIT_OK,
    "sensor_stop": EXIT_OK,
    "caller": EXIT_OK,
    "rsi_timeout": EXIT_RSI_TIMEOUT,
    "motion_fault": EXIT_MOTION_FAULT,
}


def exit_code_for(kind: HaltKind | None) -> int:
    return _EXIT_BY_HALT[kind]


@dataclass(frozen=True)
class EmulatorSummary:
    cycles: int  # closed cycles (packets the robot produced and judged)
    answered: int
    late: int
    max_consecutive_late: int
    invalid: dict[str, int]  # rejected answers by kind
    protocol_errors: dict[str, int]  # the protocol layer's reasons behind malformed & co
    stopped: bool  # RSI ended before the requested length (Stop = 1, timeout, fault, caller)
    stop_kind: HaltKind | None
    stop_reason: str | None
    exit_code: int
    rtt_us: dict[str, float | None]  # send -> matching answer: p50, p99, p999, max
    send_jitter_us: dict[str, float | None]  # actual send - deadline: p50, p99, max
    final_pose: list[float]  # RIst X Y Z (mm) A B C (deg), in BASE
    final_commanded_pose: list[float]  # RSol
    final_axes: list[float]  # AIPos A1..A6 (deg)
    final_commanded_axes: list[float]  # ASPos
    max_step_mm: float  # largest commanded TCP translation in one cycle
    max_step_deg: float  # largest commanded TCP rotation in one cycle
    poscorr_clamped_cycles: dict[str, int]  # cycles where LowerLim/UpperLim/MaxRotAngle bit
    faults: dict[str, int]  # what the fault options did
    socket_errors: dict[str, int]
    setup: dict[str, Any] = field(default_factory=dict)  # cycle, IPOC step, limits, ...

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)
