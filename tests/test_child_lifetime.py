"""fvs_rsi.child_lifetime with real processes: a child ends with its parent, even a parent that
died before the child could tell the kernel; SIGTERM runs the finally blocks that end children."""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import time
from multiprocessing.connection import Connection
from pathlib import Path

import pytest

from fvs_rsi.child_lifetime import die_with_parent, exit_on_sigterm
from tests.helpers import still_running_after

CTX = mp.get_context("spawn")


def _told(conn: Connection) -> None:
    conn.send(die_with_parent())


def test_a_child_of_a_living_parent_is_told_and_runs_on() -> None:
    parent, child = CTX.Pipe()
    proc = CTX.Process(target=_told, args=(child,))
    proc.start()
    assert parent.poll(30.0) and parent.recv() is True
    proc.join(10.0)
    assert proc.exitcode == 0


def _late_grandchild(middle_pid: int, survived: Path) -> None:
    # The race: the parent is gone before this child asks the kernel to follow it.
    while os.getppid() == middle_pid:
        time.sleep(0.01)
    die_with_parent(middle_pid)
    survived.write_text("the race check let an orphan run on")
    time.sleep(60.0)


def _start_and_vanish(conn: Connection, survived: Path) -> None:
    grandchild = CTX.Process(target=_late_grandchild, args=(os.getpid(), survived))
    grandchild.start()
    conn.send(grandchild.pid)
    os._exit(0)  # no exit path: as if killed


def test_a_parent_gone_before_the_child_asked_ends_the_child_at_once(tmp_path: Path) -> None:
    survived = tmp_path / "survived"
    parent, child = CTX.Pipe()
    middle = CTX.Process(target=_start_and_vanish, args=(child, survived))
    middle.start()
    assert parent.poll(30.0)
    grandchild = parent.recv()
    middle.join(10.0)
    try:
        # Its interpreter has to start before it can ask: up to a few seconds on a busy VM.
        assert still_running_after({grandchild}, 30.0) == set()
        assert not survived.exists()
    finally:
        if still_running_after({grandchild}, 0.0):
            os.kill(grandchild, signal.SIGKILL)


def test_outside_a_multiprocessing_child_the_parent_must_be_named() -> None:
    with pytest.raises(ValueError, match="parent_pid"):
        die_with_parent()


def _terminated_politely(conn: Connection, cleaned: Path) -> None:
    exit_on_sigterm()
    try:
        conn.send("ready")
        time.sleep(60.0)
    finally:
        cleaned.write_text("finally ran")


def test_sigterm_runs_the_finally_blocks_and_exits_143(tmp_path: Path) -> None:
    cleaned = tmp_path / "cleaned"
    parent, child = CTX.Pipe()
    proc = CTX.Process(target=_terminated_politely, args=(child, cleaned))
    proc.start()
    assert parent.poll(30.0) and parent.recv() == "ready"
    proc.terminate()  # SIGTERM
    proc.join(10.0)
    assert proc.exitcode == 143
    assert cleaned.read_text() == "finally ran"
