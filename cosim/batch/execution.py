"""Running a sweep's cases on ``dask.distributed``, resuming and surviving interruptions.

:func:`run_sweep` submits one :func:`cosim.batch.case.run_case` task per case that is not
done yet (see :class:`cosim.batch.store.SweepStore`) to a Dask cluster: an existing
scheduler when an address is given (``tcp://host:port``), else a :class:`LocalCluster` of
single-threaded worker processes, one per core by default. Robustness comes from Dask and
from the file layout, not from a task queue of our own:

- a case that raises is recorded as failed (error and traceback) and the sweep goes on;
- a worker process that dies has its running case re-scheduled by the scheduler on another
  (or the restarted) worker; a case that kills more than :data:`ALLOWED_WORKER_DEATHS`
  workers in a row is recorded as failed with Dask's ``KilledWorker`` error; the results of
  finished cases are released as they are collected (a result still held by the client is
  recomputed when its worker dies), and a case found done is not run again;
- results are renamed into place and records written atomically by the worker that ran the
  case, so an interrupted sweep (Ctrl-C) leaves every finished case intact; the summary is
  written after each case and once more on the way out, from the records on disk; Ctrl-C
  is taken between cases (:mod:`cosim.interrupts`), never lost in Dask's clean-up;
- running the same sweep again skips the cases that are done and runs only the others.
"""

from __future__ import annotations

import logging
import os
import signal
import time
import uuid
from asyncio import CancelledError
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import dask
from distributed import Client, Future, LocalCluster, WorkerPlugin, as_completed
from tqdm import tqdm

from cosim.batch.case import failed_record, run_case
from cosim.batch.record import COMPLETED, FAILED, PENDING, CaseRecord, write_atomic
from cosim.batch.references import resolve
from cosim.batch.store import SweepStore
from cosim.batch.summary import write_summary
from cosim.batch.sweep import Case, Sweep
from cosim.interrupts import DeferredInterrupt

logger = logging.getLogger(__name__)

ALLOWED_WORKER_DEATHS = 3
"""Workers a case may take down with it before the scheduler gives up on it
(``distributed.scheduler.allowed-failures`` of a local cluster)."""


def default_workers() -> int:
    """One worker per core available to this process."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


class IgnoreInterrupts(WorkerPlugin):
    """Worker plugin: a worker of our own local cluster ignores SIGINT.

    Ctrl-C in a terminal reaches every process of the foreground group; the client handles
    it (cancels, writes the summary, closes the cluster), so the workers need not print
    tracebacks of their own. Registered plugins are set up again on restarted workers.
    """

    name = "cosim-ignore-interrupts"

    def setup(self, worker: Any) -> None:
        try:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        except ValueError:  # not the main thread of the worker process
            logger.debug("worker %s keeps its SIGINT handler", worker.address)


@contextmanager
def dask_client(workers: int | None = None, scheduler: str | None = None) -> Iterator[Client]:
    """A Dask client: of the scheduler at ``scheduler``, else of a new local cluster.

    Parameters
    ----------
    workers
        Worker processes of the local cluster (one thread each); default one per core.
        Ignored when ``scheduler`` is given.
    scheduler
        Address of a running scheduler, e.g. ``"tcp://10.0.0.5:8786"``.

    Yields
    ------
    distributed.Client
        Closed (with the local cluster and its workers) on leaving the context.
    """
    if scheduler:
        if workers:
            logger.warning("--workers is ignored with a scheduler address")
        client = Client(scheduler)
        try:
            yield client
        finally:
            client.close()
        return
    count = workers or default_workers()
    if count < 1:
        raise ValueError(f"workers must be positive, got {count}")
    with dask.config.set({"distributed.scheduler.allowed-failures": ALLOWED_WORKER_DEATHS}):
        cluster = LocalCluster(  # no dashboard; its HTTP server on a free port
            n_workers=count, threads_per_worker=1, processes=True, dashboard_address=":0",
            scheduler_kwargs={"dashboard": False},
        )
    try:
        client = Client(cluster)
        try:
            client.register_plugin(IgnoreInterrupts())
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


@contextmanager
def _client_for(client: Client | None, workers: int | None,
                scheduler: str | None) -> Iterator[Client]:
    if client is not None:
        yield client
    else:
        with dask_client(workers, scheduler) as own:
            yield own


@dataclass(frozen=True)
class SweepOutcome:
    """What a call of :func:`run_sweep` did.

    Attributes
    ----------
    records
        One record per case of the sweep, in case order (``pending`` for cases not run).
    skipped
        Ids of the cases found done and not run again.
    ran
        Ids of the cases run by this call, in the order they finished.
    summary_csv, summary_hdf5
        The summary files.
    """

    records: tuple[CaseRecord, ...]
    skipped: tuple[str, ...]
    ran: tuple[str, ...]
    summary_csv: Path
    summary_hdf5: Path

    def count(self, status: str) -> int:
        """Number of cases with ``status``."""
        return sum(r.status == status for r in self.records)


def _pending(case: Case) -> CaseRecord:
    return CaseRecord(case.case_id, dict(case.parameters), PENDING)


def _collect(future: Future, case: Case, store: SweepStore) -> CaseRecord:
    """The record a finished task returned; a task lost with its workers is a failed case."""
    try:
        return future.result()
    except (Exception, CancelledError) as exc:  # KilledWorker, cancelled, or could not run
        logger.warning("case %s lost: %s", case.case_id, exc)
        record = failed_record(case, exc)
        write_atomic(store.record_path(case.case_id), record.to_json())
        return record


class _Summary:
    """The summary of one sweep, rewritten from the known records."""

    def __init__(self, sweep: Sweep, store: SweepStore, records: dict[str, CaseRecord]) -> None:
        self.sweep, self.store, self.records = sweep, store, records
        self.attrs = {"sweep": sweep.name, "base": str(sweep.base_path), "mode": sweep.mode,
                      "runner": sweep.runner}

    def rows(self) -> tuple[CaseRecord, ...]:
        return tuple(self.records.get(c.case_id) or _pending(c) for c in self.sweep.cases)

    def write(self) -> tuple[Path, Path]:
        return write_summary(self.store.root, self.rows(), self.sweep.parameter_keys,
                             self.attrs)

    def pick_up_finished(self, cases: list[Case], collected: set[str]) -> None:
        """For the ``cases`` of this run not ``collected`` (after an interrupt or a failure
        to start), what their record files say now: a record a worker wrote, an earlier
        run's failure when the case did not start again (a worker removes it when it
        starts the case), else pending."""
        for case in cases:
            if case.case_id in collected:
                continue
            record = self.store.read_record(case.case_id)
            if record is not None and record.status in (COMPLETED, FAILED) and (
                    record.status == FAILED or self.store.completed_record(case.case_id)):
                self.records[case.case_id] = record
            else:
                self.records.pop(case.case_id, None)


def run_sweep(
    sweep: Sweep,
    out_dir: str | Path,
    *,
    client: Client | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool = False,
) -> SweepOutcome:
    """Run the cases of ``sweep`` that are not done yet, and write the summary.

    Parameters
    ----------
    sweep
        The validated sweep.
    out_dir
        Output folder (created); must be visible to every worker.
    client
        A Dask client to use (and leave open); else one is made from ``workers`` or
        ``scheduler`` (see :func:`dask_client`) and closed at the end.
    workers, scheduler
        See :func:`dask_client`.
    progress
        Show a progress bar over the cases, with the estimated time left, on stderr.

    Returns
    -------
    SweepOutcome

    Raises
    ------
    cosim.batch.references.MissingFunctionError
        The sweep's case runner or metrics reader cannot be imported (checked before
        anything runs).
    KeyboardInterrupt
        After cancelling the cases not finished and writing the summary of those that did.
    """
    resolve(sweep.runner, "case runner")
    resolve(sweep.metrics, "metrics reader")
    store = SweepStore(Path(out_dir).resolve())
    store.create()
    records, earlier, todo = _split_done(sweep, store)
    skipped = tuple(records)
    summary = _Summary(sweep, store, {**earlier, **records})
    records = summary.records
    paths = summary.write()
    ran: list[str] = []
    logger.info("sweep %s: %d cases, %d done, %d to run", sweep.name, len(sweep.cases),
                len(skipped), len(todo))
    if todo:
        bar = tqdm(total=len(sweep.cases), initial=len(skipped), unit="case", desc=sweep.name,
                   disable=not progress, dynamic_ncols=True)
        try:
            with DeferredInterrupt() as interrupt, \
                    _client_for(client, workers, scheduler) as cluster_client:
                futures = _submit(cluster_client, sweep, store, todo)
                try:
                    for future in _finished_in_turn(futures, interrupt):
                        # the collected future is let go at once: Dask would recompute a
                        # result still held when the worker keeping it dies
                        case = futures.pop(future)
                        records[case.case_id] = _collect(future, case, store)
                        future.release()
                        ran.append(case.case_id)
                        bar.update(1)
                        failed = sum(records[c].status == FAILED for c in ran)
                        bar.set_postfix_str(f"failed {failed}")
                        summary.write()
                except BaseException:
                    cluster_client.cancel(list(futures))
                    raise
        finally:
            bar.close()
            summary.pick_up_finished(todo, set(ran))
            paths = summary.write()
    return SweepOutcome(summary.rows(), skipped, tuple(ran), *paths)


POLL_S = 0.05
"""Seconds between looks for a finished case or a noted Ctrl-C while a sweep waits [s]."""


def _finished_in_turn(futures: dict[Future, Case], interrupt: DeferredInterrupt
                      ) -> Iterator[Future]:
    """The futures as they finish, like :class:`distributed.as_completed`, with
    ``interrupt`` checked at least every :data:`POLL_S` seconds while waiting and before
    each future is handed out."""
    pending = as_completed(futures)
    while True:
        interrupt.check()
        if pending.has_ready():
            yield next(pending)
        elif pending.is_empty():
            return
        else:
            time.sleep(POLL_S)


def _split_done(sweep: Sweep, store: SweepStore
                ) -> tuple[dict[str, CaseRecord], dict[str, CaseRecord], list[Case]]:
    """Records of the cases that are done, the earlier failures of the others (kept, and
    shown in the summary, until a worker starts the case again and removes them), and the
    cases to run."""
    records: dict[str, CaseRecord] = {}
    earlier: dict[str, CaseRecord] = {}
    todo: list[Case] = []
    for case in sweep.cases:
        done = store.completed_record(case.case_id)
        if done is not None:
            records[case.case_id] = done
            continue
        previous = store.read_record(case.case_id)
        if previous is not None and previous.status == FAILED:
            earlier[case.case_id] = previous
        todo.append(case)
    return records, earlier, todo


def _submit(client: Client, sweep: Sweep, store: SweepStore, cases: list[Case],
            ) -> dict[Future, Case]:
    """One task per case; unique keys, so a scheduler never returns an older run's result."""
    return {
        client.submit(run_case, case, sweep.base, str(store.root), sweep.runner, sweep.metrics,
                      str(sweep.base_path.parent),
                      key=f"case-{case.case_id}-{uuid.uuid4().hex[:8]}", pure=False): case
        for case in cases
    }
