"""A run killed with SIGKILL leaves a readable run file holding every sample appended more
than one flush interval before the kill, with status ``running``."""

from __future__ import annotations

import sys

import h5py
import numpy as np
from sigkill_support import guaranteed_step, kill_after_reports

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



def test_sigkill_leaves_samples_up_to_the_last_flush(tmp_path):
    path = tmp_path / "killed.h5"
    received, killed_at = kill_after_reports(
        [sys.executable, "-c", _CHILD, str(path), repr(STEP_S)])
    # Plain h5py opens the killed file in SWMR read mode (the writer's flag is still set).
    with h5py.File(path, "r", swmr=True) as f:
        assert f.attrs["status"] == "running"
        n_on_disk = f["time"].shape[0]
    must_have = guaranteed_step(received, killed_at)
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
