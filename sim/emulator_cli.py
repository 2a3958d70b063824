"""fvs-rsi-emulator (also `python -m sim`): a KR 120 R2500 pro talking RSI over UDP.

    fvs-rsi-emulator --sensor HOST:PORT [--rsi-config FILE] [--start X,Y,Z,A,B,C | --axes ...]
        [--tool X,Y,Z,A,B,C] [--base X,Y,Z,A,B,C] [--frame base|tool] [--mode relative|absolute]
        [--cycle-ms 4|12] [--ipoc-step 4] [--timeout-budget 100] [--duration S | --cycles N]
        [--summary FILE] [--trajectory FILE] [limits, lag, timing and fault options]

Poses are mm and degrees (KUKA X Y Z A B C, R = Rz(A)·Ry(B)·Rx(C)): --start is the TCP in
the base, --tool the TCP in the flange frame (X out of the flange), --base the base in the
robot root. Exit codes: 0 done or Stop = 1 from the sensor, 2 bad flags / file / start pose,
3 RSI timeout (KSS29002), 4 a motion fault (axis limit or speed, TCP speed, POSCORRMON).
"""

from __future__ import annotations

import argparse
import asyncio
import dataclasses
import ipaddress
import math
import signal
import sys
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import orjson
import uvloop

from fvs_rsi.config import PoscorrLimits
from fvs_rsi.errors import FvsRsiError
from fvs_rsi.pose import pose_to_matrix
from fvs_rsi.protocol.ethernet_config import EthernetConfigError, read_ethernet_config
from sim.emulator import Emulator, EmulatorConfig
from sim.ethernet_setup import UnsupportedConfig, setup_from_ethernet_config
from sim.faults import FaultConfig
from sim.poscorr import Poscorr, PoscorrMonitor
from sim.robot_model import DEFAULT_START_AXES_DEG, RobotConfig, StartError
from sim.rsi_robot import RsiSetup, wire_pose
from sim.servo_lag import ServoLag
from sim.summary import EXIT_USAGE, EmulatorSummary

PROG = "fvs-rsi-emulator"


class UsageError(FvsRsiError):
    """A user error: one line, exit 2."""


def _floats(count: int, what: str) -> Callable[[str], tuple[float, ...]]:
    def parse(text: str) -> tuple[float, ...]:
        try:
            values = tuple(float(v) for v in text.split(","))
        except ValueError:
            raise argparse.ArgumentTypeError(f"{what}: not numbers: {text!r}") from None
        if len(values) != count or not all(math.isfinite(v) for v in values):
            raise argparse.ArgumentTypeError(f"{what}: need {count} finite comma-separated values")
        return values

    return parse


def _fraction(text: str) -> float:
    value = float(text)
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"{text!r} is not a fraction in [0, 1]")
    return value


def _non_negative(text: str) -> float:
    value = float(text)
    if not (value >= 0.0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number >= 0")
    return value


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r} must be >= 1")
    return value


def _address(text: str) -> tuple[str, int]:
    host, sep, port = text.rpartition(":")
    host = host.strip("[]")
    if not sep or not port.isdigit() or not 0 <= int(port) <= 65535:
        raise argparse.ArgumentTypeError(f"{text!r} is not HOST:PORT")
    if host == "localhost":
        host = "127.0.0.1"
    try:
        ipaddress.ip_address(host)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{host!r} is not an IP address") from None
    return host, int(port)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    net = p.add_argument_group("RSI link")
    net.add_argument(
        "--sensor",
        type=_address,
        help="the sensor's HOST:PORT (default: the --rsi-config file's IP_NUMBER and PORT)",
    )
    net.add_argument(
        "--bind",
        type=_address,
        help="the robot's own HOST:PORT (default: "
        "loopback, ephemeral port; the wildcard address for a remote sensor)",
    )
    net.add_argument(
        "--rsi-config", type=Path, help="RSI_EthernetConfig.xml: SEND list, SENTYPE, HOLDON"
    )
    net.add_argument("--sentype", help="SENTYPE answers must carry (default ImFree)")
    net.add_argument(
        "--cycle-ms",
        type=float,
        default=4.0,
        choices=(4.0, 12.0),
        metavar="4|12",
        help="#IPO_FAST (4) or #IPO (12)",
    )
    net.add_argument("--ipoc-step", type=_positive_int, default=4)
    net.add_argument("--ipoc-start", type=int, default=1_000_000)
    net.add_argument(
        "--timeout-budget",
        type=_positive_int,
        default=100,
        help="ETHERNET Timeout: late cycles before RSITimeout",
    )
    net.add_argument("--timeout-mode", choices=("consecutive", "cumulative"), default="consecutive")
    net.add_argument(
        "--holdon",
        type=int,
        choices=(0, 1),
        help="HOLDON for every RKorr component (default 0, or the --rsi-config file's)",
    )

    pose = p.add_argument_group("robot")
    start = pose.add_mutually_exclusive_group()
    start.add_argument(
        "--start",
        type=_floats(6, "--start"),
        metavar="X,Y,Z,A,B,C",
        help="start TCP pose in BASE, mm/deg",
    )
    start.add_argument(
        "--axes",
        type=_floats(6, "--axes"),
        metavar="A1,...,A6",
        help="start axes, deg (default " + ",".join(f"{v:g}" for v in DEFAULT_START_AXES_DEG) + ")",
    )
    pose.add_argument(
        "--tool",
        type=_floats(6, "--tool"),
        metavar="X,Y,Z,A,B,C",
        help="TCP in the flange frame, mm/deg (default: the flange)",
    )
    pose.add_argument(
        "--base",
        type=_floats(6, "--base"),
        metavar="X,Y,Z,A,B,C",
        help="BASE in the robot root, mm/deg (default: the root)",
    )
    pose.add_argument("--frame", choices=("base", "tool"), default="base", help="RefCorrSys")
    pose.add_argument("--mode", choices=("relative", "absolute"), default="relative")
    pose.add_argument(
        "--lower-lim-mm",
        type=_floats(3, "--lower-lim-mm"),
        default=(-500.0, -500.0, -500.0),
        metavar="X,Y,Z",
    )
    pose.add_argument(
        "--upper-lim-mm",
        type=_floats(3, "--upper-lim-mm"),
        default=(500.0, 500.0, 500.0),
        metavar="X,Y,Z",
    )
    pose.add_argument("--max-rot-deg", type=float, default=45.0, help="POSCORR MaxRotAngle")
    pose.add_argument("--mon-max-trans-mm", type=float, default=600.0, help="POSCORRMON MaxTrans")
    pose.add_argument("--mon-max-rot-deg", type=float, default=50.0, help="POSCORRMON MaxRotAngle")
    pose.add_argument("--tcp-speed-mm-s", type=float, default=250.0, help="T1: 250")
    pose.add_argument("--lag-cycles", type=int, default=2, help="servo dead time, cycles")
    pose.add_argument(
        "--lag-ms", type=_non_negative, default=12.0, help="servo first-order time constant"
    )

    run = p.add_argument_group("run")
    length = run.add_mutually_exclusive_group()
    length.add_argument("--duration", type=_non_negative, metavar="S")
    length.add_argument("--cycles", type=_positive_int, metavar="N")
    run.add_argument("--summary", type=Path, metavar="FILE", help="write the JSON summary")
    run.add_argument("--trajectory", type=Path, metavar="FILE", help="write the per-cycle CSV")
    run.add_argument(
        "--spin-us",
        type=_non_negative,
        default=1000.0,
        help="busy-wait this long before each send (precision vs CPU)",
    )
    run.add_argument(
        "--realtime-priority",
        type=int,
        default=0,
        metavar="N",
        help="SCHED_FIFO priority (needs root; 0 = off)",
    )
    run.add_argument("--quiet", action="store_true", help="print only the final line")

    f = p.add_argument_group("faults (seeded)")
    f.add_argument("--drop-answers", type=_fraction, default=0.0, metavar="FRAC")
    f.add_argument("--drop-packets", type=_fraction, default=0.0, metavar="FRAC")
    f.add_argument("--duplicate-packets", type=_fraction, default=0.0, metavar="FRAC")
    f.add_argument("--reorder-packets", type=_fraction, default=0.0, metavar="FRAC")
    f.add_argument("--delay-answers-ms", type=_non_negative, default=0.0, metavar="MS")
    f.add_argument("--delay-fraction", type=_fraction, default=1.0, metavar="FRAC")
    f.add_argument("--outage-at", type=int, metavar="CYCLE", help="first cycle of an outage")
    f.add_argument("--outage-cycles", type=int, default=0, metavar="N")
    f.add_argument("--send-jitter-us", type=_non_negative, default=0.0, metavar="US")
    f.add_argument("--seed", type=int, default=0)
    return p


def _matrix_mm_deg(values: Sequence[float]) -> np.ndarray:
    """A KUKA frame given in mm/deg as a 4x4 transform in metres."""
    x, y, z, a, b, c = values
    return pose_to_matrix(x * 1e-3, y * 1e-3, z * 1e-3, a, b, c)


def config_from_args(args: argparse.Namespace) -> tuple[EmulatorConfig, tuple[str, int]]:
    """The emulator's configuration and the sensor address; UsageError on a bad combination."""
    rsi = RsiSetup(
        cycle_s=args.cycle_ms * 1e-3,
        ipoc_start=args.ipoc_start,
        ipoc_step=args.ipoc_step,
        timeout_budget=args.timeout_budget,
        timeout_mode=args.timeout_mode,
    )
    sensor = args.sensor
    if args.rsi_config is not None:
        try:
            ethernet = read_ethernet_config(args.rsi_config)
            rsi = setup_from_ethernet_config(ethernet, rsi)
        except (EthernetConfigError, UnsupportedConfig) as exc:
            raise UsageError(f"--rsi-config: {exc}") from None
        if sensor is None:
            sensor = (ethernet.ip_number, ethernet.port)
    if sensor is None:
        raise UsageError("--sensor HOST:PORT is required (or an --rsi-config file naming it)")
    if args.sentype is not None:
        rsi = dataclasses.replace(rsi, sentype=args.sentype)
    if args.holdon is not None:
        rsi = dataclasses.replace(rsi, holdon=(bool(args.holdon),) * 6)
    try:
        limits = PoscorrLimits(
            lower_m=tuple(v * 1e-3 for v in args.lower_lim_mm),
            upper_m=tuple(v * 1e-3 for v in args.upper_lim_mm),
            max_rot_deg=args.max_rot_deg,
        )
        poscorr = Poscorr(
            mode=args.mode,
            frame=args.frame,
            limits=limits,
            monitor=PoscorrMonitor(args.mon_max_trans_mm * 1e-3, args.mon_max_rot_deg),
        )
        lag = ServoLag(delay_cycles=args.lag_cycles, time_constant_s=args.lag_ms * 1e-3)
        faults = FaultConfig(
            drop_answers=args.drop_answers,
            drop_packets=args.drop_packets,
            duplicate_packets=args.duplicate_packets,
            reorder_packets=args.reorder_packets,
            delay_answers_s=args.delay_answers_ms * 1e-3,
            delay_fraction=args.delay_fraction,
            outage_start_cycle=args.outage_at,
            outage_cycles=args.outage_cycles,
            send_jitter_s=args.send_jitter_us * 1e-6,
            seed=args.seed,
        )
    except ValueError as exc:  # pydantic's ValidationError is a ValueError too
        raise UsageError(_one_line(exc)) from None
    if not args.tcp_speed_mm_s > 0.0:
        raise UsageError("--tcp-speed-mm-s must be > 0")
    frames: dict[str, Any] = {}  # absent flags keep RobotConfig's identity defaults
    if args.tool is not None:
        frames["t_flange_tool"] = _matrix_mm_deg(args.tool)
    if args.base is not None:
        frames["t_root_base"] = _matrix_mm_deg(args.base)
    robot = RobotConfig(
        start_axes_deg=args.axes or DEFAULT_START_AXES_DEG,
        start_pose=None if args.start is None else _matrix_mm_deg(args.start),
        poscorr=poscorr,
        lag=lag,
        max_tcp_speed_m_s=args.tcp_speed_mm_s * 1e-3,
        **frames,
    )
    if args.bind is not None:
        bind = args.bind
    elif ipaddress.ip_address(sensor[0]).is_loopback:
        bind = (sensor[0], 0)
    else:
        bind = ("::" if ipaddress.ip_address(sensor[0]).version == 6 else "0.0.0.0", 0)
    cycles = args.cycles
    if args.duration is not None:
        cycles = max(1, round(args.duration / rsi.cycle_s))
    cfg = EmulatorConfig(
        rsi=rsi,
        robot=robot,
        faults=faults,
        bind=bind,
        cycles=cycles,
        trajectory_path=args.trajectory,
        spin_s=args.spin_us * 1e-6,
        realtime_priority=args.realtime_priority,
        freeze_gc=True,
    )
    return cfg, sensor


def _one_line(exc: Exception) -> str:
    return " ".join(str(exc).split())


async def _run(emu: Emulator) -> EmulatorSummary:
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, emu.stop, f"interrupted by {sig.name}")
    try:
        return await emu.run()
    finally:
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.remove_signal_handler(sig)


def _start_lines(emu: Emulator, sensor: tuple[str, int]) -> list[str]:
    cfg, state = emu.cfg, emu.robot.state
    host, port = emu.local_address
    length = f"{cfg.cycles} cycles" if cfg.cycles else "until stopped (Ctrl-C)"
    start_pose = ", ".join(f"{v:.2f}" for v in wire_pose(state.t_cmd).as_tuple())
    start_axes = ", ".join(f"{v:.2f}" for v in state.axes_cmd_deg)
    return [
        f"{PROG}: KR 120 R2500 pro on {host}:{port} -> sensor {sensor[0]}:{sensor[1]}, "
        f"{cfg.rsi.cycle_s * 1e3:g} ms cycle, IPOC step {cfg.rsi.ipoc_step}, ETHERNET Timeout "
        f"{cfg.rsi.timeout_budget} ({cfg.rsi.timeout_mode}), SENTYPE {cfg.rsi.sentype}, {length}",
        emu.robot.model.describe(),
        cfg.faults.describe(),
        f"start: RSol {start_pose} (mm, deg in BASE); ASPos {start_axes} (deg)",
    ]


def _end_line(summary: EmulatorSummary) -> str:
    jitter, rtt = summary.send_jitter_us, summary.rtt_us
    tail = f", stopped: {summary.stop_reason}" if summary.stopped else ""
    clamped = summary.poscorr_clamped_cycles
    if any(clamped.values()):
        tail += (
            f", POSCORR limits clamped the correction in {clamped['translation']} cycles "
            f"(translation) / {clamped['rotation']} (rotation)"
        )
    return (
        f"{PROG}: {summary.cycles} cycles, {summary.answered} answered, {summary.late} late "
        f"(max {summary.max_consecutive_late} in a row), invalid {summary.invalid or 0}, "
        f"send jitter p99 {jitter['p99']} us, rtt p50 {rtt['p50']} us{tail}"
    )


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: 2 after printing the problem, 0 after --help
        return exc.code if isinstance(exc.code, int) else EXIT_USAGE
    try:
        cfg, sensor = config_from_args(args)
        for path in (args.summary, args.trajectory):
            if path is not None and not path.parent.is_dir():
                raise UsageError(f"cannot write {path}: no directory {path.parent}")
        emu = Emulator(cfg, sensor)
        emu.bind()
    except (UsageError, StartError) as exc:
        return _error(str(exc))
    except OSError as exc:
        return _error(f"cannot bind {cfg.bind[0]}:{cfg.bind[1]}: {exc.strerror}")
    if not args.quiet:
        print("\n".join(_start_lines(emu, sensor)), flush=True)
    try:
        summary = uvloop.run(_run(emu))
    except OSError as exc:  # the trajectory file could not be opened
        return _error(str(exc))
    if summary.stop_kind in ("rsi_timeout", "motion_fault"):
        print(f"{PROG}: {summary.stop_reason}", file=sys.stderr)
    for note in summary.setup.get("notes", []):
        print(f"{PROG}: {note}", file=sys.stderr)
    if args.summary is not None:
        try:
            data = orjson.dumps(summary.to_dict(), option=orjson.OPT_INDENT_2) + b"\n"
            args.summary.write_bytes(data)
        except OSError as exc:
            return _error(f"cannot write {args.summary}: {exc.strerror}")
    print(_end_line(summary), flush=True)
    return summary.exit_code


def _error(message: str) -> int:
    print(f"{PROG}: error: {message}", file=sys.stderr)
    return EXIT_USAGE
