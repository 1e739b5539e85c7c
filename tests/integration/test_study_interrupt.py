"""Ctrl-C during ``cosim run``: the run stops before its next step, exit status 130, and the
run file is readable, marked failed with the interrupt.

Python's own handler would raise the KeyboardInterrupt wherever the main thread is; inside
a pythonfmu vehicle slave (where a co-simulation spends most of its time) the FMU's wrapper
turns it into a rejected step, which the master retried in halves, and the run went on to
the end with exit status 0 (``cosim.interrupts``).
"""

from __future__ import annotations

import h5py
import pytest
from interrupt_support import interrupted_cosim

from cosim.paths import REPO_ROOT
from cosim.results import samples_written

PAPER = REPO_ROOT / "examples" / "paper.toml"


@pytest.mark.parametrize("solver", ["cosim", "monolithic"])
def test_ctrl_c_stops_a_run_between_steps_and_leaves_a_readable_file(tmp_path, solver):
    out = tmp_path / "run.h5"
    # SIGINT once a reader sees samples in the file (after the first flush, a second or so
    # into the steps): well into the crossing, whatever the set-up took
    returncode, stderr = interrupted_cosim(
        ["run", str(PAPER), "--solver", solver, "-o", str(out), "--no-progress"],
        ready=lambda: (samples_written(out) or 0) > 0)
    assert returncode == 130, stderr
    assert "interrupted" in stderr
    with h5py.File(out, "r") as run:
        assert run.attrs["status"] == "failed"
        assert "Ctrl-C" in run.attrs["error"]
        steps = run["time"].shape[0]
        assert 0 < steps < 2741  # stopped in the middle of the crossing (2741 steps)
        if "retries" in run["events"]:
            assert run["events/retries"].shape[0] == 0  # no step rejected on the way


def _statuses(folder):
    out = {}
    for path in sorted(folder.glob("*.h5")):
        with h5py.File(path, "r") as run:
            out[path.name] = (run.attrs["status"], str(run.attrs.get("error", "")))
    return out


@pytest.mark.parametrize("to", ["group", "main"])
def test_ctrl_c_stops_a_parallel_study_and_starts_no_further_run(tmp_path, to):
    """``cosim study --workers 2``: Ctrl-C (to the whole process group, as a terminal sends
    it, or to the main process only, as ``timeout -s INT`` does) stops the running runs
    before their next step and starts none of the others; each run file left is completed
    or failed naming the interrupt, and the completed runs are named with the command that
    reports them. Before, the study ran every queued run to its end after the interrupt
    (the workers never heard of it), and could hang for good on the pool's queue lock."""
    runs = tmp_path / "runs"

    def started() -> bool:
        return any((samples_written(p) or 0) > 0 for p in runs.glob("*.h5"))

    returncode, stderr = interrupted_cosim(
        ["study", str(PAPER), "--workers", "2", "--out", str(tmp_path), "--no-progress",
         "--set", "solver.duration_s=6"], ready=started, to_group=to == "group")
    assert returncode == 130, stderr
    assert "study interrupted" in stderr and "cosim study: interrupted" in stderr
    statuses = _statuses(runs)
    assert 0 < len(statuses) < 6, statuses  # six runs in the study
    for name, (status, error) in statuses.items():
        assert status == "completed" or (status == "failed" and "Ctrl-C" in error), name
    completed = [n for n, (status, _) in statuses.items() if status == "completed"]
    assert all(name in stderr for name in completed)
    assert not (tmp_path / "report.html").exists()
