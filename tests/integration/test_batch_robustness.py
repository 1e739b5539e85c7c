"""A worker killed in the middle of a case, and a sweep interrupted with Ctrl-C.

The slow passage runner notes each start of a case (case id and process id) in
``runs.log`` before it waits :data:`cosim.batch.testing.SLOW_CASE_S` seconds, so the tests
know which worker process to kill and how often each case started.
"""

from __future__ import annotations

import os
import signal
import threading
import time
from pathlib import Path

from interrupt_support import interrupted_cosim, wait_for

from cosim.batch import load_sweep, read_summary, run_sweep
from cosim.batch.execution import ALLOWED_WORKER_DEATHS
from cosim.batch.record import COMPLETED, FAILED, PENDING
from cosim.batch.store import SweepStore, verify_result
from cosim.batch.testing import SLOW_CASE_S, passage_metrics, read_runs_log
from cosim.paths import REPO_ROOT
from cosim.scenario.config import load_scenario

PAPER = REPO_ROOT / "examples" / "paper.toml"


def write_sweep(folder: Path, starts: list[float], runner: str = "slow_passage_runner") -> Path:
    path = folder / "sweep.toml"
    path.write_text(
        f'[sweep]\nname = "slow"\nbase = "{PAPER}"\n'
        f'runner = "cosim.batch.testing:{runner}"\n'
        'metrics = "cosim.batch.testing:read_metrics_file"\n'
        f'[parameters]\n"earthquake.start_s" = {starts}\n',
        encoding="utf-8",
    )
    return path


def test_a_worker_killed_in_the_middle_of_a_case_has_the_case_rerun(tmp_path):
    sweep = load_sweep(write_sweep(tmp_path, [0.54, 3.11, 5.67]))
    out = tmp_path / "out"
    killed: list[tuple[str, int, bool]] = []

    def kill_first_worker() -> None:
        if wait_for(lambda: read_runs_log(out), 60.0):
            case, pid = read_runs_log(out)[0]
            time.sleep(SLOW_CASE_S / 4)  # well inside the case
            unfinished = not SweepStore(out).record_path(case).exists()
            os.kill(pid, signal.SIGKILL)
            killed.append((case, pid, unfinished))

    killer = threading.Thread(target=kill_first_worker)
    killer.start()
    outcome = run_sweep(sweep, out, workers=2)
    killer.join()
    assert killed, "no case started"
    case, pid, unfinished = killed[0]
    assert unfinished, "the case had finished before its worker was killed"
    starts = read_runs_log(out)
    pids = [p for c, p in starts if c == case]
    assert len(pids) == 2 and pids[1] != pid  # re-run once, by another (restarted) process
    assert sorted(c for c, _ in starts) == sorted([case, *(c.case_id for c in sweep.cases)])
    assert [r.status for r in outcome.records] == [COMPLETED] * 3
    killed_record = next(r for r in outcome.records if r.case_id == case)
    expected = passage_metrics(load_scenario(PAPER).with_overrides(
        {"earthquake.start_s": killed_record.parameters["earthquake.start_s"]}))
    assert killed_record.metrics == expected


def test_a_case_that_kills_every_worker_it_runs_on_fails_alone(tmp_path):
    """After ALLOWED_WORKER_DEATHS + 1 deaths the scheduler gives up on the case (Dask's
    KilledWorker); it is recorded as failed and the other cases complete, each run once: a
    finished case whose worker dies later is neither recomputed nor its files deleted (it
    had run up to three times)."""
    sweep = load_sweep(write_sweep(tmp_path, [0.54, -1.0, 3.11], "crashing_passage_runner"))
    out = tmp_path / "out"
    outcome = run_sweep(sweep, out, workers=2)
    assert [r.status for r in outcome.records] == [COMPLETED, FAILED, COMPLETED]
    crashed = outcome.records[1]
    assert "KilledWorker" in crashed.error
    starts = [c for c, _ in read_runs_log(out) if c == crashed.case_id]
    assert len(starts) == ALLOWED_WORKER_DEATHS + 1
    others = [c for c, _ in read_runs_log(out) if c != crashed.case_id]
    assert sorted(others) == sorted(r.case_id for r in outcome.records if r is not crashed)
    assert "KilledWorker" in read_summary(outcome.summary_hdf5).row(crashed.case_id)["error"]


def test_an_interrupted_sweep_keeps_its_finished_cases_and_a_rerun_runs_only_the_rest(
        tmp_path):
    """Ctrl-C (SIGINT to the process group, as a terminal sends it) in the middle of a sweep
    of six 2-second cases on two workers: exit status 130, the finished cases intact and
    listed completed in the summary, the others pending; the re-run starts only those."""
    path = write_sweep(tmp_path, [0.0, 1.0, 2.0, 3.0, 4.0, 5.0])
    out = tmp_path / "out"
    store = SweepStore(out)
    sweep = load_sweep(path)

    def finished() -> list[str]:
        return [c.case_id for c in sweep.cases if store.completed_record(c.case_id)]

    returncode, stderr = interrupted_cosim(
        ["batch", str(path), "--workers", "2", "--out", str(out), "--no-progress"],
        ready=lambda: len(finished()) >= 2)
    assert returncode == 130, stderr
    done = finished()
    assert 2 <= len(done) < 6
    table = read_summary(out / "summary.h5")
    for case_id, status in zip(table.case_id, table.status, strict=True):
        assert status == (COMPLETED if case_id in done else PENDING)
        assert verify_result(store.result_path(case_id)) == (case_id in done)
    started_before = len(read_runs_log(out))

    outcome = run_sweep(sweep, out, workers=2)
    assert sorted(outcome.skipped) == sorted(done)
    assert sorted(outcome.ran) == sorted(set(table.case_id) - set(done))
    assert outcome.count(COMPLETED) == 6
    rerun = [c for c, _ in read_runs_log(out)[started_before:]]
    assert sorted(rerun) == sorted(outcome.ran)
