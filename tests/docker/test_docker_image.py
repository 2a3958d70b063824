"""The image built and run for real: scripts/docker-test.sh (its five checks) where dockerd can
run, i.e. as root on Linux with docker.io installed or installable. Elsewhere: skipped, with the
reason printed (pytest -ra)."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "scripts" / "docker-test.sh"
# A cold run (debootstrap, wheels, build, five checks) took 9.5 min on the 2-core CI machine.
TIMEOUT_S = 900
CHECKS = 5

pytestmark = pytest.mark.docker


def why_not_here() -> str | None:
    """Why dockerd cannot run here (None: it can)."""
    if not sys.platform.startswith("linux"):
        return "docker-test.sh needs Linux"
    if os.geteuid() != 0:
        return "docker-test.sh needs root (it installs docker.io and starts dockerd)"
    if not (shutil.which("dockerd") or shutil.which("apt-get")):
        return "no dockerd and no apt-get to install docker.io"
    return None


@pytest.mark.skipif(why_not_here() is not None, reason=str(why_not_here()))
def test_the_image_builds_and_passes_its_five_checks() -> None:
    run = subprocess.run(
        ["bash", str(SCRIPT)], capture_output=True, text=True, timeout=TIMEOUT_S, check=False
    )
    print(run.stdout)  # the verdicts and the measured timing, in the test's output
    verdicts = dict(re.findall(r"^check (\d) (PASS|FAIL):", run.stdout, re.M))
    assert run.returncode == 0, f"exit {run.returncode}:\n{run.stdout}\n{run.stderr[-2000:]}"
    assert verdicts == {str(n): "PASS" for n in range(1, CHECKS + 1)}, run.stdout
