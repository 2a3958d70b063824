"""Write the robot-side RSI files (Ethernet file, context, fvs_rsi.src, notes), or check them.

`fvs-rsi rsi-config --out DIR [--rsi-version 3|4|5]` writes them from the service's config: the
robot must send to the sensor PC's address (--sensor-ip, else [rsi] host when it is a real
address), on [rsi] port, with SENTYPE [rsi] sentype; the context (fvs_rsi.rsix for RSI 4/5, the
fvs_rsi.rsi trio for RSI 3) wires ETHERNET to POSCORR and STOP with the [rsi.poscorr] limits.
`fvs-rsi rsi-config --check DIR_OR_FILE` reads a user's files: an Ethernet file alone, or a
context and the Ethernet file its ConfigFile names, checked as a pair.
"""

from __future__ import annotations

import argparse
import ipaddress
from pathlib import Path

from fvs_rsi.commands import CommandError
from fvs_rsi.config import Settings, load_settings
from fvs_rsi.protocol.ethernet_config import (
    EthernetConfigError,
    render_ethernet_config,
    service_config,
)
from fvs_rsi.protocol.krl_program import RSI_VERSIONS, ipo_mode, render_krl_program
from fvs_rsi.protocol.robot_notes import render_robot_notes
from fvs_rsi.protocol.rsi_files import (
    CONTEXT_FILES,
    ETHERNET_CONFIG_FILE,
    KRL_FILE,
    NOTES_FILE,
    check_files,
    context_texts,
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", type=Path, help="TOML config file (default: $FVS_CONFIG)")
    job = parser.add_mutually_exclusive_group(required=True)
    job.add_argument("--out", type=Path, help="directory to write the three files into")
    job.add_argument(
        "--check",
        type=Path,
        metavar="DIR_OR_FILE",
        help="check a user's files: a directory, a context (.rsix, .rsi.xml) or an Ethernet file",
    )
    parser.add_argument(
        "--rsi-version",
        type=int,
        choices=RSI_VERSIONS,
        default=5,
        help="the controller's RSI: 4/5 load an .rsix, 3 the .rsi trio (default 5)",
    )
    parser.add_argument(
        "--sensor-ip", help="the service PC's address on the robot network (IP_NUMBER)"
    )
    parser.add_argument("--force", action="store_true", help="overwrite existing files")


def run(args: argparse.Namespace) -> int:
    settings = load_settings(args.config)
    if args.check is not None:
        return _check(args.check, settings)
    sensor_ip = _sensor_ip(args.sensor_ip, settings.rsi.host)
    return _write(args.out, sensor_ip, settings, args.force, args.rsi_version)


def _sensor_ip(flag: str | None, host: str) -> str:
    if flag is not None:
        try:
            address = ipaddress.ip_address(flag)
        except ValueError:
            raise CommandError(f"--sensor-ip {flag!r} is not an IP address") from None
    else:
        address = ipaddress.ip_address(host)
        if address.is_unspecified:
            raise CommandError(
                f"[rsi] host is {host} (listen on every interface), which the robot cannot "
                "send to: give the sensor PC's address with --sensor-ip"
            )
    return str(address)


def _write(out: Path, sensor_ip: str, settings: Settings, force: bool, rsi_version: int) -> int:
    rsi = settings.rsi
    try:
        mode = ipo_mode(settings.control.cycle_s)
    except ValueError as exc:
        raise CommandError(f"[control] cycle_s: {exc}") from None
    if rsi.port == 0:
        raise CommandError("[rsi] port is 0 (any free port): the robot needs the fixed port")
    try:
        ethernet = service_config(sensor_ip, rsi.port, rsi.sentype, rsi.extra_answer)
    except EthernetConfigError as exc:
        raise CommandError(str(exc)) from None
    context_files = CONTEXT_FILES[rsi_version]
    files = {
        ETHERNET_CONFIG_FILE: render_ethernet_config(ethernet),
        **context_texts(settings, rsi_version),
        KRL_FILE: render_krl_program(
            mode, rsi_version, rsi.tool_number, rsi.base_number, rsi.sensor_ready_input
        ),
        NOTES_FILE: render_robot_notes(
            rsi, ethernet, mode, rsi_version, context_files, ETHERNET_CONFIG_FILE
        ),
    }
    existing = [name for name in files if (out / name).exists()]
    if existing and not force:
        raise CommandError(f"{out}: {', '.join(existing)} already there (use --force)")
    try:
        out.mkdir(parents=True, exist_ok=True)
        for name, text in files.items():
            # KRL files are edited on Windows controllers: CRLF there, LF elsewhere.
            newline = "\r\n" if name == KRL_FILE else "\n"
            (out / name).write_text(text, encoding="ascii", newline=newline)
    except OSError as exc:
        raise CommandError(f"{out}: cannot write: {exc.strerror}") from None
    # Read back what was written: the files on disk are what the robot will get.
    problems = check_files(out / context_files[0], settings)[1]
    if problems:
        raise CommandError(f"written files do not check: {problems[0]}")
    for name in files:
        print(out / name)
    return 0


def _check(target: Path, settings: Settings) -> int:
    lines, problems = check_files(target, settings)
    for line in lines:
        print(line)
    for problem in problems:
        print(f"  problem: {problem}")
    return 1 if problems else 0
