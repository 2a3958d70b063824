"""What the Dockerfile promises, read from its text (tests/docker/ builds and runs it for real)."""

import re
import shlex
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCKERFILE = (ROOT / "Dockerfile").read_text()


def instructions(name: str) -> list[str]:
    """The arguments of every ``name`` instruction, continuation lines joined."""
    joined = re.sub(r"\\\n\s*", " ", DOCKERFILE)
    return [m.group(1) for m in re.finditer(rf"^{name}\s+(.*)$", joined, re.M)]


def default_of(text: str) -> str:
    """``${VAR:-default}`` as the build sees it without --build-arg: the default."""
    return re.sub(r"\$\{\w+:-([^}]*)\}", r"\1", text)


def test_every_copied_path_exists() -> None:
    sources = [
        src
        for args in instructions("COPY")
        if "--from=" not in args
        for src in shlex.split(default_of(args))[:-1]
    ]
    assert sources, "no COPY lines found"
    for src in sources:
        assert (ROOT / src).exists(), src


def test_entry_point_is_a_console_script_and_runs_serve() -> None:
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert instructions("ENTRYPOINT") == ['["fvs-rsi"]'] and "fvs-rsi" in scripts
    assert instructions("CMD") == ['["serve"]']


def test_runs_as_non_root_with_libusb_and_the_config_path() -> None:
    assert re.search(r"^USER (?!root)\w+", DOCKERFILE, re.M)
    assert "libusb-1.0-0" in DOCKERFILE
    env = " ".join(instructions("ENV"))
    assert "FVS_CONFIG=/etc/fvs-rsi/config.toml" in env and "FVS_CONTAINER=1" in env
    assert "EXPOSE 49152/udp" in DOCKERFILE


def test_builds_online_by_default_and_offline_from_a_wheel_directory() -> None:
    assert instructions("ARG")[0] == "BASE=python:3.11-slim"  # before the first FROM
    assert instructions("FROM") == ["${BASE} AS build", "${BASE}"]  # multi-stage, one base
    assert "WHEELS=" in instructions("ARG")
    assert "--no-index --find-links /wheels" in DOCKERFILE


def test_bakes_no_config() -> None:
    copied = [shlex.split(default_of(args))[-1] for args in instructions("COPY")]
    assert not [dest for dest in copied if dest.startswith("/etc")], copied
    assert "config/" not in " ".join(instructions("COPY"))


def test_health_is_the_status_file_being_fresh_and_sigterm_stops_it() -> None:
    (health,) = instructions("HEALTHCHECK")
    assert "$FVS_STATUS_FILE" in health and "-newermt" in health
    assert "FVS_STATUS_FILE=/run/fvs-rsi/status.json" in " ".join(instructions("ENV"))
    assert instructions("STOPSIGNAL") == ["SIGTERM"]
