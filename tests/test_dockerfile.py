"""Docker cannot build here: check what the Dockerfile relies on instead."""

import re
import shlex
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCKERFILE = (ROOT / "Dockerfile").read_text()


def test_every_copied_path_exists() -> None:
    sources = []
    for line in DOCKERFILE.splitlines():
        if line.startswith("COPY") and "--from=" not in line:
            sources += shlex.split(line)[1:-1]
    assert sources, "no COPY lines found"
    for src in sources:
        assert (ROOT / src).exists(), src


def test_entry_point_is_a_console_script_and_runs_serve() -> None:
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    entry = re.search(r'^ENTRYPOINT \["([^"]+)"\]', DOCKERFILE, re.M)
    cmd = re.search(r'^CMD \["([^"]+)"\]', DOCKERFILE, re.M)
    assert entry and entry.group(1) in scripts
    assert cmd and cmd.group(1) == "serve"


def test_runs_as_non_root_with_libusb_and_the_config_path() -> None:
    assert re.search(r"^USER (?!root)\w+", DOCKERFILE, re.M)
    assert "libusb-1.0-0" in DOCKERFILE
    assert "FVS_CONFIG=/etc/fvs-rsi/config.toml" in DOCKERFILE
    assert "EXPOSE 49152/udp" in DOCKERFILE
