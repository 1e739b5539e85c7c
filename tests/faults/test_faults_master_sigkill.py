"""A master run killed with SIGKILL leaves an HDF5 file that opens and holds every step up to
the last flush (at most one flush interval, 1 s, of wall time lost).

A child process runs the split oscillator (exact LTI mocks) with the master's HDF5 recorder
and reports each step it has recorded on its standard output; the parent kills it after
about 3 s. The file must open, say ``running`` (nobody closed it), and hold complete rows
for at least every step the child reported more than one flush interval (plus a margin for
the pipe) before the kill; those rows must equal a run of the same system in this process,
bit for bit.
"""

from __future__ import annotations

import sys

import numpy as np
from sigkill_support import guaranteed_step, kill_after_reports

from cosim.master.execution import Execution
from cosim.master.hdf5_recorder import read_results
from cosim.master.observers import MemoryRecorder
from cosim.master.schemes import make_scheme
from cosim.master.testing.systems import oscillator_mocks

H = 0.001

_CHILD = """
import sys, time
from cosim.master.execution import Execution
from cosim.master.hdf5_recorder import HDF5Recorder
from cosim.master.observers import Observer
from cosim.master.schemes import make_scheme
from cosim.master.testing.systems import oscillator_mocks

class Report(Observer):
    def recorded(self, step, time_, system, diagnostics):
        print(step, flush=True)
        time.sleep(0.002)

Execution(oscillator_mocks(), make_scheme("jacobi"),
          [HDF5Recorder(sys.argv[1], flush_interval=1.0), Report()]).run(1e4, 0.001)
"""


def test_sigkill_leaves_every_step_up_to_the_last_flush(tmp_path):
    path = tmp_path / "killed.h5"
    received, killed_at = kill_after_reports([sys.executable, "-c", _CHILD, str(path)])
    results = read_results(path)
    assert results["status"] == "running"
    n = len(results["time"])
    safe = guaranteed_step(received, killed_at)
    assert n - 1 >= safe > 0
    assert np.allclose(results["time"], np.arange(n) * H, rtol=0, atol=1e-12)
    assert len(results["iterations"]) == n - 1
    memory = MemoryRecorder()
    Execution(oscillator_mocks(), make_scheme("jacobi"), [memory]).run(n * H, H)
    for name in ("left.x", "right.x"):
        assert np.array_equal(results["columns"][name], memory.values(name)[:n]), name
