"""The command line starts without the slow imports it does not need.

``cosim --help`` used to take about 2 s, ``cosim summary`` as long: every command module
imported matplotlib, Dask, scipy.signal and the compiled physics at start-up (about 1.7 s of
imports). Each command now imports what its work needs when it runs. These tests import in
a fresh interpreter and list the heavy packages that were loaded.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

HEAVY = ("matplotlib", "distributed", "dask", "scipy.signal", "scipy.stats", "numba")


def _loaded_after(code: str, watched: tuple[str, ...] = HEAVY) -> set[str]:
    """The modules of ``watched`` in ``sys.modules`` after running ``code`` in a new
    process."""
    probe = f"{code}\nimport sys\nprint(' '.join(m for m in {watched!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         check=True)
    return set(out.stdout.split())


def test_the_parser_of_every_command_loads_no_heavy_package():
    assert _loaded_after("from cosim.cli import build_parser; build_parser()") == set()


@pytest.mark.parametrize("module, allowed", [
    ("cosim.results.reader", set()),          # cosim summary, compare
    ("cosim.scenario.config", set()),
    ("cosim.ground_motion", set()),
    ("cosim.study.run", {"numba"}),           # a run: the compiled physics, not Dask
])
def test_library_modules_load_only_what_they_need(module, allowed):
    assert _loaded_after(f"import {module}") <= allowed


def test_a_worker_process_of_vehicle_fmus_loads_no_run_file_or_build_code():
    """A worker process (``solver.cores``) imports :mod:`cosim.master.remote` and, to
    unpickle the FMU class of a study run, :mod:`cosim.study.retries`: neither may bring the
    run file's writer and summary (h5py, SciPy's FFT for the spectra) or the FMU builders,
    which cost it about 0.25 s before its first step, on the run's critical path."""
    watched = ("h5py", "scipy.fft", "cosim.results.summary", "cosim.results.writer",
               "cosim.fmu_build")
    assert _loaded_after("import cosim.master.remote, cosim.study.retries", watched) == set()
    # the names stay where they were, loaded on first use
    assert _loaded_after("from cosim.results import RunWriter, summary_metrics",
                         watched) >= {"h5py", "cosim.results.summary", "cosim.results.writer"}


def test_the_commands_still_find_what_they_import_when_they_run(tmp_path):
    """A command's deferred imports are exercised: ``cosim record --synthetic`` imports the
    ground-motion processing (scipy.signal) inside its run."""
    out = subprocess.run([sys.executable, "-m", "cosim", "record", "--synthetic", "--json"],
                         capture_output=True, text=True, check=True, cwd=tmp_path)
    rows = json.loads(out.stdout)
    assert [row["component"] for row in rows] == ["SYNTHETIC E-W", "SYNTHETIC N-S",
                                                  "SYNTHETIC U-D"]
    assert all(row["pga_g"] != 0 for row in rows)
