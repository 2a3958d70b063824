"""The status file: created at start, replaced whole on every write."""

import json
from pathlib import Path

import pytest

from fvs_rsi.service.status_file import StatusFile


def test_created_at_start_and_replaced_whole(tmp_path: Path) -> None:
    path = tmp_path / "status.json"
    status = StatusFile(path)
    assert json.loads(path.read_text()) == {"event": "starting"}
    status.write({"cycles": 250, "state": "tracking", "delay": None})
    assert json.loads(path.read_text()) == {"cycles": 250, "state": "tracking", "delay": None}
    assert [p.name for p in tmp_path.iterdir()] == ["status.json"]  # no temporary file left


def test_a_path_that_cannot_be_written_fails_at_start(tmp_path: Path) -> None:
    with pytest.raises(OSError):
        StatusFile(tmp_path / "no-such-dir" / "status.json")
