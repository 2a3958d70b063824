"""Check a cell before the first run: config, network, camera, realtime, robot files, clock.

Each line is ok, warn or fail with what to do about it; exit 0 when nothing failed, 1 otherwise.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from rich.console import Console
from rich.markup import escape
from rich.table import Table

from fvs_rsi.doctor.camera import check_camera
from fvs_rsi.doctor.cell import check_config, check_robot_files
from fvs_rsi.doctor.host import check_clock, check_cpus, check_realtime
from fvs_rsi.doctor.network import check_address, check_port
from fvs_rsi.doctor.result import Check

_STYLE = {"ok": "green", "warn": "yellow", "fail": "bold red"}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", type=Path, help="TOML config file (default: $FVS_CONFIG)")
    parser.add_argument("--rsi-dir", type=Path, help="the robot's files (rsi-config --out DIR)")
    parser.add_argument("--json", action="store_true", help="one JSON object instead of a table")


def run_checks(config: Path | None, rsi_dir: Path | None) -> list[Check]:
    config_check, settings = check_config(config)
    checks = [config_check]
    if settings is not None:
        checks += [
            check_address(settings.rsi),
            check_port(settings.rsi),
            check_camera(settings.vision),
            check_realtime(settings.rsi),
            check_cpus(settings.rsi),
            check_robot_files(rsi_dir, settings),
        ]
    checks.append(check_clock())
    return checks


def run(args: argparse.Namespace) -> int:
    checks = run_checks(args.config, args.rsi_dir)
    failed = any(c.status == "fail" for c in checks)
    if args.json:
        print(json.dumps({"ok": not failed, "checks": [c.to_dict() for c in checks]}, indent=2))
    else:
        table = Table(title="fvs-rsi doctor")
        for column in ("check", "status", "detail", "fix"):
            table.add_column(column, overflow="fold")
        for c in checks:
            status = f"[{_STYLE[c.status]}]{c.status}[/]"
            table.add_row(c.name, status, escape(c.detail), escape(c.fix))
        Console().print(table)
    return 1 if failed else 0
