"""``cosim run`` killed with SIGKILL mid-way leaves a run file that opens, says ``running``
and holds complete samples up to the last flush: at most one flush interval (``output.flush_s``
= 1 s, the default) of wall time lost.

The child is the command line itself, running the study fault scenario with 2 ms macro steps
over the whole crossing (about 3400 steps, far more than it can do before the kill on a fast
machine) with its progress bar on standard error, which reports the
macro steps recorded; the parent also reads the run file while it is written (SWMR) and kills
the child about 3 s after its first report. As in ``test_results_crash.py`` and
``test_faults_master_sigkill.py``, every step the child reported more than one flush interval
(plus a margin for the pipe) before the kill must be in the file; its samples must be whole
rows in every signal and equal, bit for bit, the first samples of the same run carried to its
end in this process.
"""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import time

import h5py
from sigkill_support import RUN_FOR_S, guaranteed_step
from study_fault_scenario import assert_prefix_of, cli_arguments, scenario

from cosim.results import RunFile, samples_written
from cosim.study.run import run_scenario

KILLED_STEP_S = 0.002
LONG = {"solver__duration_s": 30.0, "solver__step_s": KILLED_STEP_S, "earthquake__scale": 1.0}
"""A run of about 3400 steps (the crossing ends it at 6.8 s) under the record at its own
strength: it lasts well beyond the kill (a few milliseconds a step)."""

_STEPS = re.compile(rb"(\d+)/(\d+) \[")


def _watch(child: subprocess.Popen, path) -> tuple[list, list]:
    """Read the child's progress until RUN_FOR_S after its first report; (reports, polls):
    (steps recorded, parent clock) and (samples a reader saw in the file, parent clock)."""
    reports, polls = [], []
    while not reports or reports[-1][1] - reports[0][1] <= RUN_FOR_S:
        chunk = child.stderr.read1(65536)
        assert chunk, "the run ended before it was killed"
        now = time.monotonic()
        counts = [int(done) for done, _ in _STEPS.findall(chunk)]
        if counts and counts[-1] > 0:
            reports.append((counts[-1], now))
            seen = samples_written(path)
            if seen is not None:
                polls.append((seen, now))
    return reports, polls


def _run_and_kill(path):
    """Start ``cosim run`` with its progress bar, SIGKILL it RUN_FOR_S after its first
    report; (reports, polls, parent clock at the kill)."""
    args = [*cli_arguments(path, **LONG), "--progress"]
    args.remove("--no-progress")
    with subprocess.Popen([sys.executable, "-m", "cosim", *args],
                          stdout=subprocess.DEVNULL, stderr=subprocess.PIPE) as child:
        try:
            reports, polls = _watch(child, path)
        finally:
            killed_at = time.monotonic()
            child.send_signal(signal.SIGKILL)
    assert child.returncode == -signal.SIGKILL
    return reports, polls, killed_at


def test_sigkill_of_cosim_run_keeps_every_sample_up_to_the_last_flush(tmp_path):
    path = tmp_path / "killed.h5"
    reports, polls, killed_at = _run_and_kill(path)
    with RunFile(path) as run:
        assert run.status == "running"
        n = run.samples
    safe = guaranteed_step(reports, killed_at)
    assert n >= safe + 1 > 1  # steps 0..safe
    assert polls and n >= max(count for count, _ in polls)
    with h5py.File(path, "r", swmr=True) as f:  # whole rows: every signal reached len(time)
        lengths = []
        f["signals"].visititems(lambda name, ds: lengths.append(ds.shape[0])
                                if ds.attrs.get("kind") == "series" else None)
        assert lengths and min(lengths) >= f["time"].shape[0] == n
    # The reference is the same run to its end in this process: the samples the killed run
    # left are its first n, bit for bit (a run cut shorter would model a shorter line beyond
    # the bridge, whose round-off the coupling iterations carry to the 1e-8 level at 2 ms
    # steps).
    reference = tmp_path / "reference.h5"
    run_scenario(scenario(**LONG), reference)
    assert assert_prefix_of(path, reference) == n
