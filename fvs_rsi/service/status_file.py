"""The status file (``fvs-rsi serve --status-file``, or $FVS_STATUS_FILE): the service's
cycles, supervisor state and robot delay as one JSON object, rewritten with every
once-a-second summary by the supervision task.

Its age is a liveness signal from outside the process (the container's HEALTHCHECK asks that it
be at most a few seconds old): it is only rewritten while the event loop runs and supervises.
The write goes to a sibling file that is then renamed over the old one, so a reader sees the
whole previous status or the whole new one, never a half-written file.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import orjson


class StatusFile:
    """Opened (created) at construction, so a path that cannot be written is an error at start
    (OSError), not a silent gap once the service runs."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._tmp = path.with_name(f".{path.name}.tmp")
        self.write({"event": "starting"})

    def write(self, status: dict[str, Any]) -> None:
        self._tmp.write_bytes(orjson.dumps(status))
        os.replace(self._tmp, self.path)
