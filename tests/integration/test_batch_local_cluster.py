"""Sweeps on a two-worker LocalCluster: results, summary, failures and resumption.

The case runner is the closed-form passage runner of :mod:`cosim.batch.testing`, so every
metric is checked against an independent calculation; one cluster serves the module.
"""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from cosim.batch import dask_client, load_sweep, read_summary, run_sweep
from cosim.batch.record import COMPLETED, FAILED
from cosim.batch.references import MissingFunctionError
from cosim.batch.store import SweepStore
from cosim.batch.testing import passage_metrics, passage_runner, read_metrics_file
from cosim.paths import REPO_ROOT
from cosim.scenario.config import load_scenario

PAPER = REPO_ROOT / "examples" / "paper.toml"


def write_sweep(folder: Path, parameters: str, runner: str = "passage_runner",
                metrics: str = "read_metrics_file") -> Path:
    path = folder / "sweep.toml"
    path.write_text(
        f'[sweep]\nname = "test"\nbase = "{PAPER}"\n'
        f'runner = "cosim.batch.testing:{runner}"\n'
        f'metrics = "cosim.batch.testing:{metrics}"\n'
        f"[parameters]\n{parameters}",
        encoding="utf-8",
    )
    return path


@pytest.fixture(scope="module")
def client():
    with dask_client(workers=2) as c:
        yield c


def test_four_cases_on_two_workers_equal_the_same_cases_run_one_by_one(tmp_path, client):
    """Each summary metric equals the metric of the case's scenario file run alone (exactly:
    the same deterministic computation) and the closed form of the passage."""
    sweep = load_sweep(write_sweep(tmp_path, '"earthquake.start_s" = [0.54, 3.11]\n'
                                             '"train.speed_kmh" = [120, 160]\n'))
    outcome = run_sweep(sweep, tmp_path / "out", client=client)
    assert len(client.scheduler_info()["workers"]) == 2
    assert outcome.count(COMPLETED) == 4 and len(outcome.ran) == 4
    store = SweepStore(tmp_path / "out")
    table = read_summary(outcome.summary_hdf5)
    assert table.case_id == [c.case_id for c in sweep.cases]
    for case in sweep.cases:
        assert store.result_path(case.case_id).is_file()
        alone = tmp_path / f"alone-{case.case_id}.h5"
        passage_runner(store.scenario_path(case.case_id), alone)
        expected = read_metrics_file(alone)
        row = table.row(case.case_id)
        assert {k: row[k] for k in expected} == expected
        closed = passage_metrics(load_scenario(PAPER).with_overrides(case.overrides))
        assert expected == closed
    with outcome.summary_csv.open(newline="") as stream:
        rows = list(csv.DictReader(stream))
    assert [r["case_id"] for r in rows] == table.case_id
    assert all(float(r["train_on_bridge_s [s]"]) == table.row(r["case_id"])["train_on_bridge_s"]
               for r in rows)


def test_a_broken_parameter_fails_alone_with_its_error_in_the_summary(tmp_path, client):
    sweep = load_sweep(write_sweep(tmp_path, '"train.speed_kmh" = [120, -80, 160]\n'))
    outcome = run_sweep(sweep, tmp_path / "out", client=client)
    assert [r.status for r in outcome.records] == [COMPLETED, FAILED, COMPLETED]
    table = read_summary(outcome.summary_hdf5)
    broken = sweep.cases[1].case_id
    assert "train.speed_kmh: must be positive" in table.row(broken)["error"]
    assert "Traceback" in table.traceback[1]
    assert table.row(sweep.cases[0].case_id)["train_on_bridge_s"] == pytest.approx(
        (207.0 + 9 * 25.0 + 20.5) / (120 / 3.6), rel=1e-12)


def test_a_rerun_runs_only_the_cases_not_done(tmp_path, client):
    """A deleted result and a truncated one are re-run; the intact cases are skipped."""
    sweep = load_sweep(write_sweep(tmp_path, '"earthquake.start_s" = [0.0, 1.0, 2.0, 3.0]\n'))
    out = tmp_path / "out"
    first = run_sweep(sweep, out, client=client)
    assert first.count(COMPLETED) == 4 and first.skipped == ()
    store = SweepStore(out)
    ids = [c.case_id for c in sweep.cases]
    kept = store.result_path(ids[0]).stat().st_mtime_ns
    store.result_path(ids[1]).unlink()
    path = store.result_path(ids[2])
    path.write_bytes(path.read_bytes()[:100])
    second = run_sweep(sweep, out, client=client)
    assert sorted(second.ran) == sorted([ids[1], ids[2]])
    assert sorted(second.skipped) == sorted([ids[0], ids[3]])
    assert second.count(COMPLETED) == 4
    assert store.result_path(ids[0]).stat().st_mtime_ns == kept
    third = run_sweep(sweep, out, client=client)
    assert third.ran == () and len(third.skipped) == 4


def test_a_missing_runner_stops_the_sweep_before_anything_runs(tmp_path):
    sweep = load_sweep(write_sweep(tmp_path, '"train.speed_kmh" = [120]\n',
                                   runner="no_such_runner"))
    with pytest.raises(MissingFunctionError, match="no_such_runner"):
        run_sweep(sweep, tmp_path / "out", workers=1)
    assert not (tmp_path / "out").exists()


def test_a_missing_metrics_reader_stops_the_sweep_before_anything_runs(tmp_path):
    """A misspelt metrics reader is named before any case is simulated (it had been found
    only after every case ran, each then failing with its result left unpromoted)."""
    sweep = load_sweep(write_sweep(tmp_path, '"train.speed_kmh" = [120]\n',
                                   metrics="read_metrics_fil"))
    with pytest.raises(MissingFunctionError, match="read_metrics_fil"):
        run_sweep(sweep, tmp_path / "out", workers=1)
    assert not (tmp_path / "out").exists()


def test_a_sweep_runs_on_an_existing_scheduler_given_by_address(tmp_path, client):
    """`--scheduler tcp://host:port`: the cases run on that scheduler's workers, which stay
    up afterwards; metrics as in the closed form."""
    address = client.scheduler.address
    assert address.startswith("tcp://")
    sweep = load_sweep(write_sweep(tmp_path, '"train.speed_kmh" = [90, 180]\n'))
    outcome = run_sweep(sweep, tmp_path / "out", scheduler=address)
    assert outcome.count(COMPLETED) == 2
    for record in outcome.records:
        speed_mps = record.parameters["train.speed_kmh"] / 3.6
        assert record.metrics["first_vehicle_on_bridge_s"] == (207.0 + 20.5) / speed_mps
    assert len(client.scheduler_info()["workers"]) == 2


def _blas_threads() -> list[int]:
    import numpy as np
    from threadpoolctl import threadpool_info

    np.ones((4, 4)) @ np.ones((4, 4))  # BLAS loaded
    return [p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas"]


def test_the_local_workers_run_blas_on_one_thread(client):
    """One single-threaded worker per core: BLAS's own pool would oversubscribe the cores.
    Dask's nanny starts each worker with ``OPENBLAS_NUM_THREADS=1`` (and OMP, MKL alike;
    ``distributed.nanny.pre-spawn-environ``), which the local cluster relies on."""
    per_worker = client.run(_blas_threads)
    assert len(per_worker) == 2
    assert all(threads and set(threads) == {1} for threads in per_worker.values())


def test_earlier_failures_survive_a_rerun_that_starts_no_case(tmp_path, client, monkeypatch):
    """A failed case's record (error, traceback) stays, in its file and in the summary, when
    the next run cannot start (here: the cluster cannot be made); only a worker starting the
    case again removes it. Before, every record not completed was deleted first."""
    from cosim.batch import execution

    sweep = load_sweep(write_sweep(tmp_path, '"train.speed_kmh" = [120, -80]\n'))
    run_sweep(sweep, tmp_path / "out", client=client)
    broken = sweep.cases[1].case_id
    store = SweepStore(tmp_path / "out")
    assert store.read_record(broken).status == FAILED

    def no_cluster(*args, **kwargs):
        raise OSError("no scheduler at tcp://nowhere:8786")

    monkeypatch.setattr(execution, "_client_for", no_cluster)
    with pytest.raises(OSError, match="no scheduler"):
        run_sweep(sweep, tmp_path / "out")
    record = store.read_record(broken)
    assert record.status == FAILED and "must be positive" in record.error
    table = read_summary(tmp_path / "out" / "summary.h5")
    assert table.row(broken)["status"] == FAILED
    assert "must be positive" in table.row(broken)["error"]
    monkeypatch.undo()
    again = run_sweep(sweep, tmp_path / "out", client=client)  # re-run: the case runs again
    assert again.ran == (broken,)
    assert store.read_record(broken).status == FAILED
