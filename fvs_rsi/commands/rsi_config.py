"""Write the robot-side RSI files (RSI_EthernetConfig.xml, fvs_rsi.src, notes), or check one.

`fvs-rsi rsi-config --out DIR` writes the three files from the service's config: the robot must
send to the sensor PC's address (--sensor-ip, else [rsi] host when it is a real address), on
[rsi] port, with SENTYPE [rsi] sentype. `fvs-rsi rsi-config --check FILE` reads a user's own
RSI_EthernetConfig.xml and says what the robot sends and reads and what does not match.
"""

from __future__ import annotations

import argparse
import ipaddress
from pathlib import Path

from fvs_rsi.commands import CommandError
from fvs_rsi.config import Settings, load_settings
from fvs_rsi.protocol.ethernet_config import (
    EthernetConfig,
    EthernetConfigError,
    read_ethernet_config,
    render_ethernet_config,
    service_config,
)
from fvs_rsi.protocol.krl_program import ipo_mode, render_krl_program
from fvs_rsi.protocol.robot_notes import render_robot_notes

ETHERNET_CONFIG_FILE = "RSI_EthernetConfig.xml"
KRL_FILE = "fvs_rsi.src"
NOTES_FILE = "fvs_rsi_robot_notes.txt"
RKORR_TAGS = tuple(f"RKorr.{axis}" for axis in "XYZABC")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", type=Path, help="TOML config file (default: $FVS_CONFIG)")
    job = parser.add_mutually_exclusive_group(required=True)
    job.add_argument("--out", type=Path, help="directory to write the three files into")
    job.add_argument("--check", type=Path, metavar="FILE", help="read a user's config file")
    parser.add_argument(
        "--sensor-ip", help="the service PC's address on the robot network (IP_NUMBER)"
    )
    parser.add_argument("--force", action="store_true", help="overwrite existing files")


def run(args: argparse.Namespace) -> int:
    settings = load_settings(args.config)
    if args.check is not None:
        return _check(args.check, settings)
    return _write(args.out, _sensor_ip(args.sensor_ip, settings.rsi.host), settings, args.force)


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


def _write(out: Path, sensor_ip: str, settings: Settings, force: bool) -> int:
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
    files = {
        ETHERNET_CONFIG_FILE: render_ethernet_config(ethernet),
        KRL_FILE: render_krl_program(mode),
        NOTES_FILE: render_robot_notes(rsi, ethernet, mode),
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
    # Read back what was written: the file on disk is what the robot will get.
    try:
        read_ethernet_config(out / ETHERNET_CONFIG_FILE)
    except EthernetConfigError as exc:
        raise CommandError(f"written file does not read back: {exc}") from None
    for name in files:
        print(out / name)
    return 0


def _check(path: Path, settings: Settings) -> int:
    try:
        ethernet = read_ethernet_config(path)
    except EthernetConfigError as exc:
        raise CommandError(str(exc)) from None
    print(
        f"{path}: robot sends to {ethernet.ip_number}:{ethernet.port}, SENTYPE {ethernet.sentype}"
    )
    print(f"  sends: {', '.join(ethernet.sent_elements) or '(nothing but IPOC)'}")
    print(f"  reads: {', '.join(ethernet.read_elements) or '(nothing)'}")
    problems = mismatches(ethernet, settings)
    for problem in problems:
        print(f"  problem: {problem}")
    return 1 if problems else 0


def mismatches(ethernet: EthernetConfig, settings: Settings) -> list[str]:
    """What in a robot's config keeps the service from working, one phrase each."""
    rsi = settings.rsi
    problems = []
    if ethernet.port != rsi.port:
        problems.append(f"PORT {ethernet.port} but the service listens on [rsi] port {rsi.port}")
    if ethernet.sentype != rsi.sentype:
        problems.append(f"SENTYPE {ethernet.sentype} but [rsi] sentype is {rsi.sentype}")
    if ethernet.onlysend:
        problems.append("ONLYSEND TRUE: the robot ignores every answer")
    if "RIst" not in ethernet.sent_elements:
        problems.append("DEF_RIst is not sent: the service needs the actual TCP pose")
    holdon = ethernet.holdon
    for tag in RKORR_TAGS:
        if tag not in holdon:
            problems.append(f"{tag} is not read: the correction cannot reach POSCORR")
        elif holdon[tag] != 0:
            problems.append(f"{tag} HOLDON is not 0: a late answer would repeat the increment")
    if "Stop" not in holdon:
        problems.append("Stop is not read: the service cannot end RSI_MOVECORR() cleanly")
    return problems
