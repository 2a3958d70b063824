"""The config and the robot's files: valid, safe to serve, and consistent with each other."""

from __future__ import annotations

from pathlib import Path

from fvs_rsi.config import ANY_ROBOT, ConfigError, Settings, load_settings
from fvs_rsi.doctor.result import Check
from fvs_rsi.errors import FvsRsiError
from fvs_rsi.protocol.rsi_files import check_files
from fvs_rsi.service.safety_checks import UnsafeStart, check_serve_safety


def check_config(path: Path | None) -> tuple[Check, Settings | None]:
    try:
        settings = load_settings(path)
    except ConfigError as exc:
        return Check("config", "fail", str(exc).splitlines()[0], "fix the key named"), None
    rsi, vision = settings.rsi, settings.vision
    robots = "any (*)" if ANY_ROBOT in rsi.allowed_robots else ", ".join(rsi.allowed_robots)
    camera = vision.source + (f" (serial {vision.serial})" if vision.serial else "")
    where = str(path) if path is not None else "defaults + FVS_ environment"
    detail = (
        f"{where}: serves {rsi.host}:{rsi.port}, robots {robots or 'none listed'}, "
        f"camera {camera}, tool {rsi.tool_number} base {rsi.base_number}"
    )
    try:
        check_serve_safety(settings, with_vision=True)
    except UnsafeStart as exc:
        return Check("config", "fail", detail, str(exc)), settings
    return Check("config", "ok", detail), settings


def check_robot_files(rsi_dir: Path | None, settings: Settings) -> Check:
    if rsi_dir is None:
        return Check(
            "robot files",
            "warn",
            "not checked",
            "give --rsi-dir with the files copied to the controller",
        )
    try:
        lines, problems = check_files(rsi_dir, settings)
    except FvsRsiError as exc:
        return Check("robot files", "fail", str(exc), "write them: fvs-rsi rsi-config --out DIR")
    if problems:
        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        return Check(
            "robot files",
            "fail",
            problems[0] + more,
            f"fvs-rsi rsi-config --check {rsi_dir} lists them; rewrite with rsi-config --out",
        )
    return Check("robot files", "ok", lines[0].split(":", 1)[0] + " and its context agree")
