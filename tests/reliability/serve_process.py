"""``fvs-rsi serve`` as its own process, as a user (or a container) runs it, in the paper's
scenario: the synthetic D435 renders the paper's hole from the RIst the robot reports."""

from __future__ import annotations

import asyncio
import contextlib
import json
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from sim import paper_scenario

START_TIMEOUT_S = 60.0
READER_END_TIMEOUT_S = 10.0


def write_paper_config(path: Path, port: int, extra: str = "") -> Path:
    """A cell config for loopback: the paper's camera mount and hole, the synthetic camera."""
    m, h = paper_scenario.CAMERA_MOUNT, paper_scenario.hole_pose_config()
    path.write_text(
        f'[rsi]\nhost = "127.0.0.1"\nport = {port}\nallowed_robots = ["127.0.0.1"]\n{extra}\n'
        f"[camera.mount]\nx = {m.x!r}\ny = {m.y!r}\nz = {m.z!r}\n"
        f"a = {m.a!r}\nb = {m.b!r}\nc = {m.c!r}\n"
        '[vision]\nsource = "synthetic"\n'
        f"[vision.synthetic.hole]\nx = {h.x!r}\ny = {h.y!r}\nz = {h.z!r}\n"
        f"a = {h.a!r}\nb = {h.b!r}\nc = {h.c!r}\n"
    )
    return path


class ServeProcess:
    """One ``python -m fvs_rsi serve`` process; its JSON log lines are collected as they come."""

    def __init__(self, config: Path, *extra_args: str) -> None:
        self.argv = [sys.executable, "-m", "fvs_rsi", "serve", "--config", str(config), *extra_args]
        self.proc: asyncio.subprocess.Process | None = None
        self.events: list[dict[str, Any]] = []
        self._reader: asyncio.Task[None] | None = None
        self._seen = asyncio.Condition()

    async def start(self) -> None:
        self.proc = await asyncio.create_subprocess_exec(
            *self.argv, stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.STDOUT
        )
        self._reader = asyncio.create_task(self._read())

    async def _read(self) -> None:
        assert self.proc is not None and self.proc.stdout is not None
        async for line in self.proc.stdout:
            with contextlib.suppress(ValueError):
                event = json.loads(line)
                async with self._seen:
                    self.events.append(event)
                    self._seen.notify_all()

    async def wait_for(self, event: str, timeout_s: float = START_TIMEOUT_S) -> dict[str, Any]:
        """The first log line with this ``event`` (waiting for it if need be)."""

        def found() -> dict[str, Any] | None:
            return next((e for e in self.events if e.get("event") == event), None)

        async with self._seen:
            await asyncio.wait_for(self._seen.wait_for(found), timeout_s)
        hit = found()
        assert hit is not None
        return hit

    async def wait_until(
        self, done: Callable[[list[dict[str, Any]]], bool], timeout_s: float = START_TIMEOUT_S
    ) -> None:
        """Until ``done(events)`` holds for the log lines so far (checked as each one comes)."""
        async with self._seen:
            await asyncio.wait_for(self._seen.wait_for(lambda: done(self.events)), timeout_s)

    @property
    def pid(self) -> int:
        assert self.proc is not None
        return self.proc.pid

    async def finish(self, timeout_s: float = 30.0) -> int:
        """Wait for the exit (after a signal) and its last log lines; its exit code."""
        assert self.proc is not None
        code = await asyncio.wait_for(self.proc.wait(), timeout_s)
        await self._end_reader()
        return code

    async def close(self) -> None:
        """Kill it if it still runs (test clean-up)."""
        if self.proc is not None and self.proc.returncode is None:
            self.proc.kill()
            await self.proc.wait()
        await self._end_reader()

    async def _end_reader(self) -> None:
        # A child that outlived the service would hold the pipe open: do not wait forever.
        if self._reader is not None:
            with contextlib.suppress(TimeoutError, asyncio.CancelledError):
                await asyncio.wait_for(self._reader, READER_END_TIMEOUT_S)
