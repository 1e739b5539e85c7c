"""A run killed with SIGKILL leaves a readable run file holding every sample appended more
than one flush interval before the kill, with status ``running``."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import h5py
import numpy as np

from cosim.results import RunFile
from cosim.results.summary import run_summary

STEP_S = 0.002

_CHILD = """
import sys, time
import numpy as np
from cosim.results import RunMetadata, RunWriter, layout

step = float(sys.argv[2])
meta = RunMetadata(scenario_toml="", record_label="none", solver="cosim", step_s=step)
writer = RunWriter(sys.argv[1], meta, flush_interval_s=1.0)
writer.define_all(layout.bridge_signals())
k = 0
while True:
    writer.append(k * step, {"bridge/midpoint_uz": np.sin(0.01 * k),
                                 "bridge/midpoint_ur": float(k)})
    print(k, flush=True)
    k += 1
    time.sleep(0.002)
"""

FLUSH_INTERVAL_S = 1.0
MARGIN_S = 0.3
"""Allowance for the pipe and scheduling delay between the child's append and the parent
reading its line (2 cores shared with other work)."""


def test_sigkill_leaves_samples_up_to_the_last_flush(tmp_path):
    path = tmp_path / "killed.h5"
    child = subprocess.Popen(
        [sys.executable, "-c", _CHILD, str(path), repr(STEP_S)], stdout=subprocess.PIPE, text=True
    )
    received = []  # (step, parent clock when its line arrived)
    try:
        start = None
        for line in child.stdout:
            now = time.monotonic()
            start = now if start is None else start
            received.append((int(line), now))
            if now - start > 3.0:
                break
        killed_at = time.monotonic()
        os.kill(child.pid, signal.SIGKILL)
    finally:
        child.wait()
    assert child.returncode == -signal.SIGKILL
    # Plain h5py opens the killed file in SWMR read mode (the writer's flag is still set).
    with h5py.File(path, "r", swmr=True) as f:
        assert f.attrs["status"] == "running"
        n_on_disk = f["time"].shape[0]
    must_have = max(k for k, t in received if t <= killed_at - FLUSH_INTERVAL_S - MARGIN_S)
    assert n_on_disk > must_have
    assert n_on_disk <= received[-1][0] + 1
    with RunFile(path) as run:
        assert run.status == "running"
        k = np.arange(run.samples)
        np.testing.assert_array_equal(run.time, k * STEP_S)
        np.testing.assert_array_equal(run.signal("bridge/midpoint_ur"), k.astype(float))
        np.testing.assert_array_equal(run.signal("bridge/midpoint_uz"), np.sin(0.01 * k))
        summary = run_summary(run)
    # The summary of the crashed run is computed from the signals that reached the file.
    assert summary["status"] == "running" and summary["metrics"] == "computed from the signals"
    assert summary["macro_steps"] == n_on_disk - 1
    assert summary["bridge"]["radial"]["peak_m"] == n_on_disk - 1
