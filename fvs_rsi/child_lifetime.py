"""A child process that dies with its parent, however the parent ends.

Why: ``daemon=True`` ends multiprocessing's children only when the parent leaves through
Python's exit path (atexit). ``docker stop`` after its grace period, ``docker kill``, the OOM
killer, an operator's ``kill -9`` or SIGTERM at its default action skip that path, and a camera
worker left behind keeps the D435 open (the next ``serve`` cannot start the camera: "device
busy") and a core busy; a worker blocked inside its frame source never reaches the loop's
``parent.is_alive()`` check, and a process pool's workers wait for their next job for ever.

Linux: ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` asks the kernel to kill this process the moment its
parent goes, whatever the parent or this process is doing (SIGKILL: it cannot be caught or
delayed by a child blocked in C code; the kernel closes the camera's and the sockets' file
descriptors). The kernel's "parent" is the *thread* that spawned the child: spawn from a thread
that lives as long as the child should (the main thread, or an executor's thread, which lives
until its executor is shut down). Elsewhere nothing is set up and the callers' own liveness
checks stand alone.
"""

from __future__ import annotations

import ctypes
import multiprocessing as mp
import os
import signal
import sys

_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def die_with_parent(parent_pid: int | None = None) -> bool:
    """Call first thing in a child: the kernel kills this process (SIGKILL) when its parent
    dies. ``parent_pid``: the parent's pid as the parent saw it (``os.getpid()`` passed in);
    by default multiprocessing's parent of this process. If the parent is already gone (it died
    between the spawn and this call, before the kernel was told: this process was reparented),
    this process is killed at once, as the kernel would have done. True where the kernel will
    do it (Linux), False where it cannot (no prctl: another platform, or a sandbox refused it)."""
    if parent_pid is None:
        parent = mp.parent_process()
        if parent is None or parent.pid is None:
            raise ValueError("die_with_parent() without parent_pid outside a multiprocessing child")
        parent_pid = parent.pid
    if not sys.platform.startswith("linux"):
        return False
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) != 0:
        return False
    # Checked after the prctl: a parent that dies from here on is the kernel's to handle.
    if os.getppid() != parent_pid:
        os.kill(os.getpid(), signal.SIGKILL)
    return True


def exit_on_sigterm() -> None:
    """SIGTERM as ``SystemExit(143)`` in the main thread, as Ctrl-C is KeyboardInterrupt: the
    caller's try/finally blocks and multiprocessing's exit path run, so the children they
    terminate and join (and subprocess.run's, which it kills) end with it, not when their own
    timeouts run out; SIGTERM's default action ends the process on the spot. For benchmarks and
    tools whose main thread owns the signal; an asyncio service installs its own handler for its
    session (and leaves SIGTERM at the default when it removes it)."""
    signal.signal(signal.SIGTERM, _exit_by_signal)


def _exit_by_signal(signum: int, _frame: object) -> None:
    raise SystemExit(128 + signum)
