"""Where a sweep keeps its files, and which of its cases are already done.

Layout of a sweep's output folder::

    OUT/
      summary.csv, summary.h5      the summary table (see cosim.batch.summary)
      cases/<id>.toml              the case's complete scenario (re-run it with `cosim run`)
      cases/<id>.h5                its result, renamed into place only when the case completed
      cases/<id>.json              its record (cosim.batch.record.CaseRecord)
      cases/<id>.<attempt>.partial.h5  a result being written; never counted as done

A case is done when its record says ``completed`` and its result file verifies: it opens as
HDF5, every object in it can be visited, and its root ``status`` attribute, when it has one,
is ``"completed"``; and the input files it records (a cosim run file's ``input_files``,
:mod:`cosim.input_record`), when it records them, still hold the bytes the run read: a
record file, vehicle parameter file or vehicle FMU changed at the same path makes the case
run again. The output folder must be visible to every worker (a shared file system
on a cluster).
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

import h5py

from cosim.batch.record import COMPLETED, CaseRecord
from cosim.input_record import ATTRIBUTE, changed_inputs

logger = logging.getLogger(__name__)

CASES_FOLDER = "cases"


class SweepStore:
    """File names of a sweep's output folder ``root``."""

    def __init__(self, root: str | Path) -> None:
        self.root = Path(root)
        self.cases = self.root / CASES_FOLDER

    def create(self) -> None:
        """Create the folders."""
        self.cases.mkdir(parents=True, exist_ok=True)

    def scenario_path(self, case_id: str) -> Path:
        """The case's scenario file."""
        return self.cases / f"{case_id}.toml"

    def result_path(self, case_id: str) -> Path:
        """The case's completed result file."""
        return self.cases / f"{case_id}.h5"

    def partial_path(self, case_id: str, attempt: str) -> Path:
        """Where one attempt of the case writes its result before it is renamed into place:
        each attempt its own file, so that an attempt still running (a remote worker after
        Ctrl-C) and a new one never write, or stamp, the same file."""
        return self.cases / f"{case_id}.{attempt}.partial.h5"

    def record_path(self, case_id: str) -> Path:
        """The case's record."""
        return self.cases / f"{case_id}.json"

    def read_record(self, case_id: str) -> CaseRecord | None:
        """The case's record, or ``None`` when there is none or it cannot be read."""
        path = self.record_path(case_id)
        try:
            return CaseRecord.from_json(path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            return None
        except (OSError, ValueError, TypeError, KeyError, json.JSONDecodeError) as exc:
            logger.warning("ignoring unreadable record %s: %s", path, exc)
            return None

    def completed_record(self, case_id: str) -> CaseRecord | None:
        """The record of a case that is done (see the module docstring), else ``None``."""
        record = self.read_record(case_id)
        if record is None or record.status != COMPLETED:
            return None
        if not verify_result(self.result_path(case_id)):
            logger.warning("case %s: result file does not verify; it will be re-run", case_id)
            return None
        changes = changed_result_inputs(self.result_path(case_id))
        if changes:
            logger.warning("case %s: its inputs are not the same now (%s); it will be re-run",
                           case_id, "; ".join(changes))
            return None
        return record


def changed_result_inputs(path: str | Path) -> list[str]:
    """The changes of the input files a result file records
    (:func:`cosim.input_record.changed_inputs`); none for a file that records none (a
    case runner of another kind) or cannot be read (:func:`verify_result` decides that)."""
    try:
        with h5py.File(path, "r") as h5:
            stored = h5.attrs.get(ATTRIBUTE)
    except (OSError, KeyError, RuntimeError, ValueError):
        return []
    return [] if stored is None else changed_inputs(stored)


def verify_result(path: str | Path) -> bool:
    """Whether ``path`` is a readable HDF5 result of a completed run.

    Opens the file, visits every group and dataset (a truncated file fails here) and checks
    the root ``status`` attribute when there is one.
    """
    try:
        with h5py.File(path, "r") as h5:
            h5.visititems(lambda name, obj: None)
            status = h5.attrs.get("status")
    except (OSError, KeyError, RuntimeError, ValueError):
        return False
    if status is None:
        return True
    if isinstance(status, bytes):
        status = status.decode("utf-8", "replace")
    return str(status) == COMPLETED
