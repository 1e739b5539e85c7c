"""Ctrl-C during ``cosim run``: the run stops before its next step, exit status 130, and the
run file is readable, marked failed with the interrupt.

Python's own handler would raise the KeyboardInterrupt wherever the main thread is; inside
a pythonfmu vehicle slave (where a co-simulation spends most of its time) the FMU's wrapper
turns it into a rejected step, which the master retried in halves, and the run went on to
the end with exit status 0 (``cosim.interrupts``).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import h5py
import pytest

from cosim.paths import REPO_ROOT

PAPER = REPO_ROOT / "examples" / "paper.toml"


def _interruptible() -> None:
    """Ctrl-C at its default in the child (a test run started in the background by a shell
    without job control has it ignored)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.parametrize("solver", ["cosim", "monolithic"])
def test_ctrl_c_stops_a_run_between_steps_and_leaves_a_readable_file(tmp_path, solver):
    out = tmp_path / "run.h5"
    proc = subprocess.Popen(
        [sys.executable, "-m", "cosim", "run", str(PAPER), "--solver", solver, "-o", str(out),
         "--no-progress"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
        preexec_fn=_interruptible,
    )
    try:
        deadline = time.monotonic() + 60.0
        while not out.exists() and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
        time.sleep(2.0)  # well into the crossing (13.7 s simulated, about as long in wall time)
        os.killpg(proc.pid, signal.SIGINT)
        _, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr
    with h5py.File(out, "r") as run:
        assert run.attrs["status"] == "failed"
        assert "Ctrl-C" in run.attrs["error"]
        steps = run["time"].shape[0]
        assert 0 < steps < 2741  # stopped in the middle of the crossing
        if "retries" in run["events"]:
            assert run["events/retries"].shape[0] == 0  # no step rejected on the way
