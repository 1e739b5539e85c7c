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


_SET_UP_CHILD = """
import os, signal, sys
import numpy as np
from cosim.results import RunMetadata, RunWriter, layout

meta = RunMetadata(scenario_toml="", record_label="none", solver="cosim", step_s=0.005)
writer = RunWriter(sys.argv[1], meta)
writer.define_all(layout.standard_signals(1))
writer.define_constant("vehicle_01/P_static", np.full(8, 7e4), "N", "static wheel loads")
os.kill(os.getpid(), signal.SIGKILL)  # as an FMU's segfault while the run is set up
"""


def test_a_run_killed_while_it_is_set_up_leaves_a_readable_file(tmp_path):
    """Killed after its declarations and before its first sample (while the FMUs are
    instantiated), the run leaves a file that opens with its metadata, its declarations and
    no sample. HDF5 refuses to open a file killed while it was open for writing outside SWMR
    mode, which the writer was in before the first sample."""
    import subprocess

    path = tmp_path / "set_up.h5"
    done = subprocess.run([sys.executable, "-c", _SET_UP_CHILD, str(path)], check=False)
    assert done.returncode == -9
    with RunFile(path) as run:
        assert run.status == "running" and run.samples == 0
        assert run.step_s == 0.005
        assert "bridge/midpoint_uz" in run.signal_keys()
        np.testing.assert_array_equal(run.constant("vehicle_01/P_static"), np.full(8, 7e4))
        # its summary (``cosim summary``) has no peaks and no steps (it failed on the empty
        # signals)
        summary = run_summary(run)
    assert summary["status"] == "running" and summary["macro_steps"] == 0
    assert summary["bridge"] is None
    assert summary["vehicles"]["vehicle_01"]["carbody_vertical"] is None


_READER = """
import sys, time
from cosim.results import RunFile
run = RunFile(sys.argv[1])
print(run.samples, flush=True)
time.sleep(30)
"""


def test_a_reader_holding_the_file_does_not_make_the_run_fail(tmp_path):
    """A process reading the run file while the run ends (a notebook following it): the
    writer's final status, wall time and metrics still reach the file. With HDF5's file
    locking the writer could not open the file again and the finished run failed."""
    import subprocess

    from cosim.results import RunMetadata, RunWriter, layout

    path = tmp_path / "watched.h5"
    meta = RunMetadata(scenario_toml="", record_label="none", solver="cosim", step_s=0.005)
    writer = RunWriter(path, meta, flush_interval_s=1e-3)
    writer.define_all(layout.bridge_signals())
    for k in range(20):
        writer.append(0.005 * k, {"bridge/midpoint_uz": -1e-3 * k, "bridge/midpoint_ur": 0.0})
    writer.flush()
    reader = subprocess.Popen([sys.executable, "-c", _READER, str(path)],
                              stdout=subprocess.PIPE, text=True)
    try:
        assert reader.stdout.readline().strip() == "20"
        writer.close()
    finally:
        reader.kill()
        reader.wait()
    with RunFile(path) as run:
        assert run.status == "completed" and run.samples == 20
        assert run.metrics()["bridge"]["vertical"]["peak_m"] == 0.019


_DECLARING_CHILD = """
import sys
import numpy as np
from cosim.results import RunMetadata, RunWriter, layout

meta = RunMetadata(scenario_toml="", record_label="none", solver="cosim", step_s=0.005)
writer = RunWriter(sys.argv[1], meta, flush_interval_s=0.01)
specs = layout.standard_signals(10)
for spec in specs:  # one opening of the file each
    writer.define(spec)
for m in range(1, 11):
    writer.define_constant(f"{layout.vehicle_group(m)}/P_static", np.full(8, 7e4), "N", "")
zero = {spec.key: np.zeros(spec.row_shape, dtype=spec.dtype) for spec in specs}
for k in range(200):
    writer.append(0.005 * k, zero)
writer.close()
"""


def test_a_reader_polling_while_the_run_is_set_up_does_not_make_it_fail(tmp_path):
    """A reader polling ``samples_written`` from the moment the file exists (as a test
    harness or a notebook waiting for the first samples does), while the writer declares
    its signals one opening at a time: the writer's openings for writing do not fail on the
    reader's lock, the reader never gets an exception, and the run completes."""
    import subprocess

    from cosim.results import samples_written

    path = tmp_path / "polled.h5"
    child = subprocess.Popen([sys.executable, "-c", _DECLARING_CHILD, str(path)],
                             stderr=subprocess.PIPE, text=True)
    import time

    seen = set()
    deadline = time.monotonic() + 120.0
    while child.poll() is None and time.monotonic() < deadline:
        if path.exists():
            seen.add(samples_written(path))
    if child.poll() is None:
        child.kill()
    assert child.wait() == 0, child.stderr.read()
    assert 0 in seen  # it read the file between the declarations, before the first sample
    with RunFile(path) as run:
        assert run.status == "completed" and run.samples == 200
