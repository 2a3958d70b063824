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
# A cold run (debootstrap, wheels, build, five checks) took 7 min here, warm runs 8-9 min with
# the 2 cores loaded by other jobs (README, Docker).
TIMEOUT_S = 900
# On a timeout the script gets SIGTERM, so that its exit trap removes the container and stops
# the dockerd it started.
CLEANUP_S = 60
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
    proc = subprocess.Popen(
        ["bash", str(SCRIPT)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )
    try:
        out, err = proc.communicate(timeout=TIMEOUT_S)
    except subprocess.TimeoutExpired:
        proc.terminate()
        out, err = proc.communicate(timeout=CLEANUP_S)
        pytest.fail(f"docker-test.sh took more than {TIMEOUT_S} s:\n{out}")
    print(out)  # the verdicts and the measured timing, in the test's output
    verdicts = dict(re.findall(r"^check (\d) (PASS|FAIL):", out, re.M))
    assert proc.returncode == 0, f"exit {proc.returncode}:\n{out}\n{err[-2000:]}"
    assert verdicts == {str(n): "PASS" for n in range(1, CHECKS + 1)}, out
