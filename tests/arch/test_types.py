"""mypy is clean on fvs_rsi/ and sim/ (its settings: [tool.mypy] in pyproject.toml), so CI runs
the type check with the tests. Its cache (.mypy_cache) keeps a rerun to a few seconds."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def test_mypy_finds_no_issue() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "mypy"],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stdout[-4000:] + done.stderr[-2000:]
    assert "Success: no issues found" in done.stdout
