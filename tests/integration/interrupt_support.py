"""Ctrl-C sent to a ``cosim`` command the way a terminal sends it: SIGINT to its process
group, once a condition shows that the command is where the test wants it."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence


def _interruptible() -> None:
    """In the child before it runs: Ctrl-C at its default. A test run started in the
    background by a shell without job control (``make test &`` in a script) inherits SIGINT
    ignored, and Python then never raises KeyboardInterrupt, as a program started that way
    should not."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def wait_for(condition: Callable[[], bool], timeout_s: float) -> bool:
    """Poll ``condition`` every 50 ms; whether it held within ``timeout_s`` [s]."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(0.05)
    return False


def interrupted_cosim(args: Sequence[str], ready: Callable[[], bool], settle_s: float = 0.0,
                      timeout_s: float = 60.0, to_group: bool = True) -> tuple[int, str]:
    """Run ``python -m cosim ARGS``, send Ctrl-C once ``ready()`` holds (and ``settle_s``
    [s] more have passed), and return its exit status and standard error. The process group
    is killed if the command outlives ``timeout_s`` [s] after the interrupt. SIGINT goes to
    the whole process group, as a terminal sends it, or with ``to_group=False`` to the
    command's own process only (as ``kill -INT PID`` or ``timeout -s INT`` send it)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "cosim", *args], stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True, start_new_session=True,
        preexec_fn=_interruptible,
    )
    try:
        if not wait_for(lambda: ready() or proc.poll() is not None, timeout_s):
            raise AssertionError(f"cosim {args[0]} not ready after {timeout_s} s")
        time.sleep(settle_s)
        (os.killpg if to_group else os.kill)(proc.pid, signal.SIGINT)
        _, stderr = proc.communicate(timeout=timeout_s)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    return proc.returncode, stderr
