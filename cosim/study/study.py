"""The paper's study of a scenario: cases (i)–(iii) and the earthquake-timing study, then the
figures and the HTML report of the results layer.

Runs (one run file each, in ``<out>/runs/``):

- ``<name>_train-only.h5``: (i) the train over the bridge, no earthquake;
- ``<name>_ec8-mass.h5``: (ii) the bridge alone with the EC8 traffic mass under the
  earthquake, started at the scenario's ``earthquake.start_s``;
- ``<name>_coupled.h5``: (iii) train and bridge under the earthquake, same start;
- ``<name>_coupled_eq<start>s.h5``: (iii) with the earthquake starting when the first
  vehicle is at the midpoints of spans 1, 3 and 5 (:data:`TIMING_STARTS_S`); ``<start>``
  with two decimals when they give the start exactly (``eq0.54s``), else its shortest exact
  form (``eq0.541s``), so two starts never share a file. The same start twice is refused.

Runs are independent; with ``workers > 1`` they run in that many processes (each process
loads its own FMUs).
"""

from __future__ import annotations

import contextlib
import logging
import math
import multiprocessing
import os
import signal
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from cosim.errors import ConfigurationError
from cosim.interrupts import stop_requested, take_stop_requests
from cosim.results.labels import start_label
from cosim.scenario.config import TIMING_STARTS_S, Scenario
from cosim.study.cores import available_cores, limit_cores
from cosim.study.run import run_scenario

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class StudyRun:
    """One run of a study: its file name, analysis case and scenario overrides."""

    file_name: str
    case: str
    overrides: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class StudyOutcome:
    """Where a study left its results: run files, figures folder, report page, failures.

    ``failures`` holds (run file, error message) of every run that failed; the report then
    covers the completed runs only.
    """

    run_files: tuple[Path, ...]
    report: Path | None
    failures: tuple[tuple[Path, str], ...] = ()

    @property
    def completed(self) -> tuple[Path, ...]:
        """Run files of the runs that completed."""
        failed = {path for path, _ in self.failures}
        return tuple(p for p in self.run_files if p not in failed)


def study_runs(scenario: Scenario, starts_s: tuple[float, ...] = TIMING_STARTS_S
               ) -> list[StudyRun]:
    """The runs of the study of ``scenario``: its three cases, then a coupled run for each
    timing start other than the scenario's own (whose coupled run that is).

    Raises
    ------
    ConfigurationError
        Two timing starts are the same (``0.0`` and ``-0.0`` included: their runs would
        be one result), or a start is not finite.
    """
    name = scenario.scenario.name
    runs = [StudyRun(f"{name}_{case}.h5", case) for case in ("train-only", "ec8-mass",
                                                              "coupled")]
    seen: dict[float, float] = {}  # start -> the first value given equal to it
    problems = []
    for start in map(float, starts_s):
        if not math.isfinite(start):
            problems.append(f"timing starts (--starts): {start!r} s is not a finite number")
        elif start in seen:
            same = "" if repr(seen[start]) == repr(start) else f" (equal to {seen[start]!r})"
            problems.append(f"timing starts (--starts): {start!r} s is given twice{same}: "
                            "the two runs would be the same run")
        else:
            seen[start] = start
    if problems:
        raise ConfigurationError(problems, f"study of {name}")
    own = scenario.earthquake.start_s
    for start in starts_s:
        if float(start) == own:  # the scenario's own coupled run already has it
            log.info("timing start %g s is the scenario's own earthquake start: its run is "
                     "%s_coupled.h5", start, name)
            continue
        runs.append(StudyRun(f"{name}_coupled_eq{start_label(start)}s.h5", "coupled",
                             (("earthquake.start_s", float(start)),)))
    return runs


def _run_one(scenario: Scenario, run: StudyRun, out_file: Path, base_dir: Path | None,
             progress: bool) -> Path:
    sc = scenario.with_overrides(dict(run.overrides)) if run.overrides else scenario
    return run_scenario(sc, out_file, case=run.case, progress=progress, base_dir=base_dir)


#: The signal the study's main process sends its workers to stop their runs
STOP_SIGNAL = signal.SIGTERM


def _start_worker(processes: int) -> None:
    """Initialiser of a study worker. First, Ctrl-C and :data:`STOP_SIGNAL` become stop
    requests that never raise where they land (:func:`cosim.interrupts.take_stop_requests`:
    a KeyboardInterrupt inside the pool's queue handling can leave its lock taken, and the
    study hung; one inside a run's set-up left its file without a status); a run then stops
    before its first or next step. Then one BLAS thread, and at most ``processes`` for a
    co-simulation's vehicle FMUs (``solver.cores``: the worker's share of the cores)."""
    take_stop_requests(signal.SIGINT, STOP_SIGNAL)
    single_threaded_blas()
    limit_cores(processes)


def _run_in_worker(scenario: Scenario, run: StudyRun, out_file: Path, base_dir: Path | None
                   ) -> Path:
    """:func:`_run_one` in a worker; none after a stop request (the pool hands a worker the
    next run before it can be cancelled)."""
    if stop_requested():
        raise KeyboardInterrupt("interrupted (Ctrl-C) before the run started")
    return _run_one(scenario, run, out_file, base_dir, False)


def _stop_workers(pool: ProcessPoolExecutor, futures: list) -> None:
    """After a Ctrl-C in the main process: drop the runs not started, ask the running ones
    to stop before their next step (:data:`STOP_SIGNAL`), and wait for them, so that each
    run file is closed (status ``failed``, the interrupt named)."""
    for future in futures:
        future.cancel()
    for child in multiprocessing.active_children():  # the pool's workers
        with contextlib.suppress(ProcessLookupError):
            os.kill(child.pid, STOP_SIGNAL)
    pool.shutdown(wait=True)


def _reusable(path: Path, scenario: Scenario, run: StudyRun, base: Path | None) -> bool:
    """Whether ``path`` holds this run completed: same scenario tables (after the run's
    overrides), case and solver, written by this version of cosim, from the input files
    (records, vehicle parameter file, vehicle FMU) a run would read now, with the same
    contents (:mod:`cosim.input_record`; a run file without that record is run again)."""
    import tomllib

    import cosim
    from cosim import input_record
    from cosim.errors import CosimError
    from cosim.results import RunFile, RunFileError, layout
    from cosim.study.input_files import run_input_files
    from cosim.study.run import anchored_vehicle_file, named_vehicle_fmu, stored_scenario_toml
    from cosim.study.setup import plan_run

    sc = scenario.with_overrides(dict(run.overrides)) if run.overrides else scenario
    try:
        anchored = anchored_vehicle_file(sc, base)
    except CosimError:
        return False  # the run itself reports it
    expected = tomllib.loads(stored_scenario_toml(anchored, run.case))
    try:
        with RunFile(path) as done:
            same = (done.status == layout.STATUS_COMPLETED and done.case == run.case
                    and done.attr("solver") == sc.solver.kind
                    and done.attr("version_cosim") == cosim.__version__
                    and done.scenario() == expected)
            stored = done.attr(input_record.ATTRIBUTE) if same else None
    except (RunFileError, OSError, KeyError):
        return False
    if not same:
        return False
    try:
        located = named_vehicle_fmu(anchored.train, base)
        now = run_input_files(plan_run(anchored, run.case), base, located)
    except (CosimError, OSError) as exc:
        log.warning("study run %s: completed earlier, but its inputs cannot be found or "
                    "checked now (%s): run again", path.name, exc)
        return False
    changes = input_record.changed_inputs(stored, now)
    if changes:
        log.warning("study run %s: completed earlier, but its inputs are not the same now "
                    "(%s): run again", path.name, "; ".join(changes))
    return not changes


def _interrupted(done: list[Path], out: Path) -> None:
    """Say which runs an interrupted study completed (``done``: run now or kept by
    ``resume``; not a file of an earlier study in the same folder) and how to report
    them."""
    if done:
        log.warning("study interrupted; completed runs: %s. Their figures and report: "
                    "cosim report %s -o %s; or go on with the same command and --resume",
                    ", ".join(p.name for p in done), " ".join(str(p) for p in done), out)
    else:
        log.warning("study interrupted before any run completed")


def single_threaded_blas() -> None:
    """Limit BLAS and OpenMP to one thread in this process (a study worker): with one run per
    core, their own thread pools oversubscribe the cores and make the small dense products
    of the physics several times slower (``docs/performance.md``)."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)


def _run_in_pool(scenario: Scenario, runs: list[StudyRun], files: list[Path],
                 base: Path | None, workers: int, finished: list[Path]
                 ) -> list[tuple[Path, str]]:
    """The runs in ``workers`` processes; (run file, error) of those that failed, and the
    files of those that completed appended to ``finished`` (also when interrupted). A Ctrl-C
    stops the running runs and drops the others (:func:`_stop_workers`)."""
    failures = []
    share = max(1, available_cores() // workers)
    pool = ProcessPoolExecutor(max_workers=workers, initializer=_start_worker,
                               initargs=(share,))
    futures = []
    try:
        futures = [pool.submit(_run_in_worker, scenario, run, path, base)
                   for run, path in zip(runs, files, strict=True)]
        for path, future in zip(files, futures, strict=True):
            try:
                future.result()
                finished.append(path)
            except Exception as exc:
                log.error("study run %s failed: %s", path.name, exc)
                failures.append((path, f"{type(exc).__name__}: {exc}"))
    except KeyboardInterrupt:  # here, or a worker's run ended by it
        _stop_workers(pool, futures)
        finished += [path for path, future in zip(files, futures, strict=False)
                     if path not in finished and future.done() and not future.cancelled()
                     and future.exception() is None]
        raise
    pool.shutdown(wait=True)
    return failures


def run_study(scenario: Scenario, out_dir: str | Path, base_dir: str | Path | None = None,
              workers: int = 1, starts_s: tuple[float, ...] = TIMING_STARTS_S,
              progress: bool = False, resume: bool = False) -> StudyOutcome:
    """Run the study of ``scenario`` into ``out_dir`` and write its figures and report.

    Parameters
    ----------
    scenario
        The scenario (its solver is used for every run).
    out_dir
        Results folder: run files in ``runs/``, figures and ``report.html`` at the top.
    base_dir
        Folder relative record files are resolved against.
    workers
        Processes running the cases in parallel (1: one after the other, here).
    starts_s
        Earthquake start times of the timing study [s].
    progress
        Progress bars (only with ``workers == 1``).
    resume
        Keep a run file that holds its run completed, of the same scenario tables, case,
        solver and cosim version, from the input files a run would read now with the same
        contents (an interrupted study goes on where it stopped); the others are run
        again.
    """
    out = Path(out_dir)
    if scenario.train.vehicle_fmu is not None:  # refused before any run: nothing written
        from cosim.study.fmus import third_party_vehicle

        third_party_vehicle(scenario.train, base_dir)
    all_runs = study_runs(scenario, tuple(starts_s))
    files = [out / "runs" / r.file_name for r in all_runs]
    base = Path(base_dir) if base_dir is not None else None
    finished: list[Path] = []  # completed by this study (kept, or run now)
    runs, to_run = [], []
    for run, path in zip(all_runs, files, strict=True):
        if resume and _reusable(path, scenario, run, base):
            log.warning("study run %s: completed earlier with this scenario, kept", path.name)
            finished.append(path)
        else:
            runs.append(run)
            to_run.append(path)
    failures: list[tuple[Path, str]] = []
    try:
        if workers <= 1:
            for run, path in zip(runs, to_run, strict=True):
                log.info("study run %s", path.name)
                try:
                    _run_one(scenario, run, path, base, progress)
                    finished.append(path)
                except Exception as exc:  # the other runs still go; the failure is reported
                    log.error("study run %s failed: %s", path.name, exc)
                    failures.append((path, f"{type(exc).__name__}: {exc}"))
        else:
            failures = _run_in_pool(scenario, runs, to_run, base, workers, finished)
    except KeyboardInterrupt:
        _interrupted([p for p in files if p in finished], out)
        raise
    failed = {p for p, _ in failures}
    done = [p for p in files if p not in failed]
    from cosim.results.report import write_report  # matplotlib, slow to import: here

    report = write_report(done, out) if done else None
    return StudyOutcome(tuple(files), report, tuple(failures))
