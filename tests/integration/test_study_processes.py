"""``solver.cores``: the vehicle FMUs of a co-simulation shared out between the master's
process and worker processes (``cosim.master.remote``) give the run file of the run with
every FMU in the master's process, dataset for dataset and bit for bit; a study running its
cases in parallel keeps each run to its share of the cores."""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import subprocess
import sys
import threading
import time
from typing import ClassVar

import h5py
import numpy as np
import pytest

from cosim.errors import ConfigurationError, SubsystemError
from cosim.paths import REPO_ROOT
from cosim.scenario.config import load_scenario
from cosim.study import cores, cosim_backend
from cosim.study.fmus import project_fmus
from cosim.study.run import run_scenario, run_scenario_file

QUICK = REPO_ROOT / "examples" / "quick.toml"
CUT = {"solver.duration_s": 0.3, "train.vehicles": 3}
"""Three vehicles (two in the master's process, one in a worker), 0.15 s on the approach and
0.3 s with the first wheelsets on the deck: the re-iterations restore the worker's FMU."""


def datasets(path) -> dict[str, np.ndarray]:
    out = {}
    with h5py.File(path) as f:
        f.visititems(lambda name, item: out.__setitem__(name, item[()])
                     if isinstance(item, h5py.Dataset) else None)
    return out


def test_vehicle_fmus_in_a_worker_give_the_run_file_of_one_process(tmp_path):
    one, two = tmp_path / "one.h5", tmp_path / "two.h5"
    assert run_scenario_file(QUICK, one, {**CUT, "solver.cores": 1}) is None
    assert run_scenario_file(QUICK, two, {**CUT, "solver.cores": 2}) is None
    a, b = datasets(one), datasets(two)
    assert a.keys() == b.keys() and len(a) > 30
    differ = [name for name in a if a[name].dtype != b[name].dtype
              or a[name].tobytes() != b[name].tobytes()]
    assert differ == []
    iterations = a["signals/coupling/iterations"]
    assert iterations.mean() > 1.5  # coupled: the worker's FMUs were restored and re-stepped


def test_a_third_party_vehicle_fmu_in_a_worker_gives_the_run_file_of_one_process(tmp_path):
    """The C vehicle FMU (its variables presented under the interface's names, in the worker
    too): the second of the quick scenario's two vehicles in a worker, the same run file."""
    c_vehicle = project_fmus(16)[1].parent / "vehicle_c.fmu"  # built with the project's
    base = load_scenario(QUICK).with_overrides({"solver.duration_s": 0.5,
                                                "train.vehicle_fmu": str(c_vehicle)})
    one, two = tmp_path / "one.h5", tmp_path / "two.h5"
    run_scenario(base.with_overrides({"solver.cores": 1}), one)
    run_scenario(base.with_overrides({"solver.cores": 2}), two)
    a, b = datasets(one), datasets(two)
    assert a.keys() == b.keys() and len(a) > 20
    assert [n for n in a if a[n].tobytes() != b[n].tobytes()] == []


class _Host:
    """Stands in for :class:`~cosim.master.remote.FmuHost`: records the workers started."""

    started: ClassVar[list[str]] = []

    def __init__(self, name: str) -> None:
        self.started.append(name)

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        return None


def test_workers_are_started_within_the_cores_allowed_and_the_vehicles(monkeypatch):
    """cores = 3: two workers; within a limit of 1 (a study worker's share, a sweep's case)
    none, every FMU built in the master's process, and the limit before it afterwards; one
    vehicle: no worker."""
    monkeypatch.setattr(cosim_backend, "FmuHost", _Host)
    monkeypatch.setattr(_Host, "started", [])
    monkeypatch.setattr(cores, "available_cores", lambda: 8)
    with contextlib.ExitStack() as stack:
        cosim_backend.vehicle_places(3, 10, stack)
    assert _Host.started == ["worker 1", "worker 2"]
    _Host.started.clear()
    with cores.cores_limited(1):
        assert cores.allowed_cores(3) == 1
        with contextlib.ExitStack() as stack:
            place = cosim_backend.vehicle_places(3, 10, stack)
        assert place(2)(dict, {"a": 1}) == {"a": 1}  # built here, in the master's process
    assert _Host.started == []
    assert cores.allowed_cores(3) == 3
    with contextlib.ExitStack() as stack:
        cosim_backend.vehicle_places(3, 1, stack)
    assert _Host.started == []
    monkeypatch.setattr(cores, "available_cores", lambda: 1)  # no more than the machine's
    assert cores.allowed_cores(3) == 1


_POLL_FOR_SAMPLES = """
import sys, time
from cosim.results import samples_written
deadline = time.monotonic() + 120.0
while time.monotonic() < deadline:
    if (samples_written(sys.argv[1]) or 0) > 0:
        print("samples", flush=True)
        break
    time.sleep(0.01)
"""
"""A reader in its own process: prints a line once the run file holds samples."""


def test_a_worker_killed_mid_run_fails_the_run_and_keeps_what_was_recorded(tmp_path):
    """SIGKILL to the worker process once the run file holds samples: the run stops with a
    SubsystemError naming the worker and its exit code, and its file is closed readable,
    marked failed with that error, with the samples recorded before."""
    out = tmp_path / "killed.h5"
    killed = []
    # the file is watched from another process, as a reader watches a run: in the writer's
    # own process HDF5 refuses to open a file for writing while it is open for reading
    poller = subprocess.Popen([sys.executable, "-c", _POLL_FOR_SAMPLES, str(out)],
                              stdout=subprocess.PIPE, text=True)

    def kill_the_worker() -> None:
        if not poller.stdout.readline():  # the poller gave up
            return
        deadline = time.monotonic() + 120.0
        while time.monotonic() < deadline:
            workers = [p for p in multiprocessing.active_children()
                       if p.name.startswith("cosim worker")]
            if workers:
                os.kill(workers[0].pid, signal.SIGKILL)
                killed.append(workers[0].pid)
                return
            time.sleep(0.01)

    watcher = threading.Thread(target=kill_the_worker)
    watcher.start()
    try:
        with pytest.raises(SubsystemError, match=r"worker process.* exited with code -9"):
            run_scenario_file(QUICK, out, {"solver.duration_s": 30.0, "solver.cores": 2,
                                           "output.flush_s": 0.05})
    finally:
        poller.kill()  # (if it is still polling, its end wakes the watcher)
        poller.wait()
        watcher.join()
    assert killed
    with h5py.File(out, "r") as run:
        assert run.attrs["status"] == "failed"
        assert "exited with code -9" in run.attrs["error"]
        assert run["time"].shape[0] > 0


@pytest.mark.parametrize("value", [0, -1, 65])
def test_cores_out_of_range_are_refused(value):
    with pytest.raises(ConfigurationError, match="cores"):
        load_scenario(QUICK).with_overrides({"solver.cores": value})
