"""Running one case inside a worker process: scenario file, runner call, result, record.

:func:`run_case` is the task a sweep submits once per case. It never raises for a failing
case: the error and its traceback go into the case's record, so the sweep goes on.

The case runner contract (the default is ``cosim.study.run:run_scenario_file``)::

    runner(scenario_path: Path, result_path: Path) -> Mapping[str, Any] | None

runs the scenario file and writes its HDF5 result to ``result_path``; it returns the peak
metrics, or ``None`` to have them read from the result file by the sweep's metrics reader
(``summary_metrics(path) -> dict``, by default ``cosim.results:summary_metrics``). The FMUs
of the case are loaded by the runner, so inside the worker process.
"""

from __future__ import annotations

import logging
import os
import time
import traceback
import uuid
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from cosim.batch.record import COMPLETED, FAILED, CaseRecord, flatten_metrics, write_atomic
from cosim.batch.references import resolve
from cosim.batch.store import SweepStore, verify_result
from cosim.batch.sweep import Case
from cosim.errors import RecordError
from cosim.scenario.config import Scenario, to_dict
from cosim.scenario.toml_writer import dumps_tables

logger = logging.getLogger(__name__)


def anchored_record_files(scenario: Scenario, base_dir: str | Path | None) -> Scenario:
    """``scenario`` with its relative record files fixed to the files ``cosim run`` of a
    scenario file in ``base_dir`` would read, so that the scenario can be written elsewhere.

    Only ``earthquake.record = "files"`` is touched. Each relative entry of
    ``earthquake.files`` is looked up as ``cosim run`` does
    (:func:`cosim.ground_motion.builder.resolve_record_path`: as given, then in ``base_dir``,
    then in the shared ground-motion folder by its bare name). A file found in the shared
    folder keeps its name (it is found there from anywhere); a file found otherwise is
    replaced by its absolute path. A file found nowhere becomes ``base_dir / name``
    (absolute), so the run's error names the base scenario's folder. Absolute entries (after
    ``~`` expansion), and every entry when ``base_dir`` is ``None``, stay as they are.
    """
    eq = scenario.earthquake
    if eq.record != "files" or base_dir is None:
        return scenario
    from cosim.ground_motion.builder import resolve_record_path  # here: numpy, scipy

    base = Path(base_dir).resolve()
    files: list[str] = []
    for name in eq.files:
        path = Path(name).expanduser()
        if path.is_absolute():
            files.append(str(path))
            continue
        try:
            found = resolve_record_path(path, base)
        except RecordError:  # found nowhere: the run's error will name the base folder
            found = base / path
        in_shared = found.is_file() and not (path.is_file() or (base / path).is_file())
        files.append(str(name) if in_shared else str(found.resolve()))
    if files == list(eq.files):
        return scenario
    return scenario.with_overrides({"earthquake.files": files})


def anchored_vehicle_fmu(scenario: Scenario, base_dir: str | Path | None) -> Scenario:
    """``scenario`` with a relative ``train.vehicle_fmu``, ``train.vehicle_mapping`` and
    vehicle parameter file (``train.vehicle`` ending in ``.toml``) fixed to the files
    ``cosim run`` of a scenario file in ``base_dir`` would load (as given, then in
    ``base_dir``; absolute), so that the scenario can be written elsewhere. A file found
    nowhere becomes ``base_dir / name``, so the run's error names the base scenario's
    folder."""
    if base_dir is None:
        return scenario
    from cosim.study.fmus import vehicle_fmu_candidates  # here: FMPy

    fixed: dict[str, str] = {}
    for key in ("vehicle_fmu", "vehicle_mapping", "vehicle"):
        name = getattr(scenario.train, key)
        if name is None or (key == "vehicle" and not name.endswith(".toml")):
            continue
        candidates = vehicle_fmu_candidates(name, base_dir)
        if candidates[0].is_absolute():
            path = str(candidates[0])
        else:
            path = str(next((p for p in candidates if p.is_file()), candidates[-1]).resolve())
        if path != name:
            fixed[f"train.{key}"] = path
    return scenario.with_overrides(fixed) if fixed else scenario


def write_case_scenario(case: Case, base: Scenario, store: SweepStore,
                        base_dir: str | Path | None = None) -> Path:
    """Write the case's complete scenario file (results directed into the case folder).

    ``base_dir`` is the base scenario file's folder: relative record files and a relative
    vehicle FMU and its mapping are fixed to the files a run of the base scenario file finds
    (:func:`anchored_record_files`, :func:`anchored_vehicle_fmu`), so the batch run and a
    later ``cosim run OUT/cases/<id>.toml`` read them wherever ``OUT`` is.

    Raises
    ------
    cosim.errors.ConfigurationError
        The overrides make an invalid scenario (the case's "broken parameter").
    """
    scenario = base.with_overrides({**case.overrides, "output.directory": str(store.cases)})
    scenario = anchored_vehicle_fmu(anchored_record_files(scenario, base_dir), base_dir)
    path = store.scenario_path(case.case_id)
    header = f"Case {case.case_id}: base scenario with overrides\n" + "\n".join(
        f"  {key} = {value!r}" for key, value in case.overrides.items()
    )
    write_atomic(path, dumps_tables(to_dict(scenario), header=header))
    return path


def _execute(case: Case, base: Scenario, store: SweepStore, runner_ref: str,
             metrics_ref: str, base_dir: str | Path | None) -> dict[str, Any]:
    store.result_path(case.case_id).unlink(missing_ok=True)  # of an earlier attempt
    store.record_path(case.case_id).unlink(missing_ok=True)  # its failure, now re-run
    scenario_path = write_case_scenario(case, base, store, base_dir)
    partial = store.partial_path(case.case_id, uuid.uuid4().hex[:12])
    runner = resolve(runner_ref, "case runner")
    returned = runner(scenario_path, partial)
    if not partial.is_file():
        raise RuntimeError(f"case runner {runner_ref} wrote no result file {partial}")
    if not verify_result(partial):
        raise RuntimeError(f"result file {partial} is unreadable or not marked completed")
    if returned is None:
        returned = resolve(metrics_ref, "metrics reader")(partial)
    if not isinstance(returned, Mapping):
        raise TypeError(f"metrics must be a mapping, got {type(returned).__name__}")
    metrics = flatten_metrics(returned)
    os.replace(partial, store.result_path(case.case_id))
    return metrics


def run_case(case: Case, base: Scenario, out_dir: str, runner_ref: str,
             metrics_ref: str, base_dir: str | Path | None = None) -> CaseRecord:
    """Run one case and write its record; the task a sweep submits for each case.

    Parameters
    ----------
    case
        The case (id, varied parameters, every override).
    base
        The sweep's base scenario.
    out_dir
        The sweep's output folder (see :class:`cosim.batch.store.SweepStore`).
    runner_ref, metrics_ref
        ``"module:function"`` of the case runner and of the metrics reader, imported here,
        in the worker.
    base_dir
        The base scenario file's folder, against which relative record files are resolved
        (:func:`write_case_scenario`); ``None``: they are written as they are.

    Returns
    -------
    CaseRecord
        ``completed`` with the metrics, or ``failed`` with the error and traceback; the same
        record is written to ``cases/<id>.json``. A case found done (its record completed
        and its result file verified, :meth:`SweepStore.completed_record`) is not run
        again: its record is returned as it is. Dask runs a task again when the worker
        holding its result dies, and a second run would first delete the finished files.
    """
    store = SweepStore(out_dir)
    store.create()
    done = store.completed_record(case.case_id)
    if done is not None:
        logger.info("case %s is done already; not run again", case.case_id)
        return done
    start = time.perf_counter()
    from cosim.study.cores import cores_limited  # here: the batch does not need the study

    try:
        with cores_limited(1):  # a sweep runs its cases in parallel: one core each
            metrics = _execute(case, base, store, runner_ref, metrics_ref, base_dir)
    except Exception as exc:
        logger.info("case %s failed: %s", case.case_id, exc)
        record = failed_record(case, exc, time.perf_counter() - start)
    else:
        record = CaseRecord(
            case_id=case.case_id,
            parameters=dict(case.parameters),
            status=COMPLETED,
            wall_time_s=time.perf_counter() - start,
            metrics=metrics,
            result=store.result_path(case.case_id).name,
        )
    write_atomic(store.record_path(case.case_id), record.to_json())
    return record


def failed_record(case: Case, exc: BaseException, wall_time_s: float = float("nan"),
                  ) -> CaseRecord:
    """The record of a case that raised ``exc`` (or whose worker was lost)."""
    text = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    return CaseRecord(
        case_id=case.case_id,
        parameters=dict(case.parameters),
        status=FAILED,
        error=f"{type(exc).__name__}: {exc}".strip(),
        traceback=text,
        wall_time_s=wall_time_s,
    )
