"""The summary table of a sweep, as CSV and as HDF5.

One row per case, in the sweep's case order: ``case_id``, the varied parameters (dotted
scenario keys), ``status``, ``error``, ``wall_time_s``, the peak metrics (names as the
metrics reader gives them, nested names joined with dots) and ``traceback``. Cases that have
not run (yet) are listed with status ``pending``; a metric a case lacks is empty in CSV and
NaN in HDF5.

``status``, ``error`` and ``wall_time_s`` are the case's (its record: ``wall_time_s`` is the
whole case on its worker). A metric whose name is already a column (the run file's own
``status`` and ``wall_time_s``, which the default metrics reader returns) is given the
prefix :data:`METRIC_PREFIX` in the flat table, ``run_status`` and ``run_wall_time_s``
(repeated until the name is free): see :func:`metric_columns`. So no CSV column name
appears twice and :meth:`SummaryTable.row` loses no value.

HDF5 layout (``layout = "cosim-sweep-summary"``, ``version = 1`` as root attributes, with
``sweep``, ``base``, ``mode`` and the counts of each status): string datasets ``case_id``,
``status``, ``error``, ``traceback``; float dataset ``wall_time_s`` (unit attribute ``s``);
groups ``parameters`` and ``metrics`` with one dataset per column, float64 when every value
is a number (NaN where missing), UTF-8 strings otherwise, a numeric one with a ``unit``
attribute where its name gives the unit (:func:`key_unit`: ``peak_m`` m, ``time_s`` s, the
car-body peaks m/s²); the datasets of ``metrics`` keep the metrics' own names (no prefix: the
group keeps them apart). The CSV columns are named by the keys, each numeric one whose key
gives a unit followed by it in brackets (``wall_time_s [s]``, ``peak_m [m]``,
``carbody_vertical.abs [m/s²]``, ``train.speed_kmh [km/h]``), so a spreadsheet shows every
unit; :meth:`SummaryTable.row` and the HDF5 datasets use the keys alone. Both files are
replaced atomically, so a summary on disk is always whole.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from cosim.batch.record import STATUSES, CaseRecord, replacing

LAYOUT = "cosim-sweep-summary"
VERSION = 1
CSV_NAME = "summary.csv"
HDF5_NAME = "summary.h5"

CASE_COLUMNS = ("case_id", "status", "error", "wall_time_s", "traceback")
"""The columns of the case's own record in the flat table (CSV, :meth:`SummaryTable.row`)."""

METRIC_PREFIX = "run_"
"""Prefix of a metric whose name is already a column of the flat table (``run_status``)."""


def metric_columns(metrics: Sequence[str], parameter_keys: Sequence[str] = ()) -> dict[str, str]:
    """The flat-table column of each metric name, in the order of ``metrics``.

    A metric keeps its name unless that name is one of :data:`CASE_COLUMNS`, a parameter
    key or the column of another metric; then it gets :data:`METRIC_PREFIX` in front, as
    often as needed to be unique (``status`` → ``run_status``). The result is the same for
    the same names, so the CSV header and :meth:`SummaryTable.row` agree.
    """
    reserved = set(CASE_COLUMNS) | set(parameter_keys)
    kept = {name for name in metrics if name not in reserved}
    taken = reserved | kept
    out: dict[str, str] = {}
    for name in metrics:
        column = name
        if name not in kept:
            column = METRIC_PREFIX + name
            while column in taken:
                column = METRIC_PREFIX + column
            taken.add(column)
        out[name] = column
    return out


@dataclass(frozen=True)
class SummaryTable:
    """A summary read back from HDF5: columns as arrays of one length (the case count)."""

    name: str
    case_id: list[str]
    status: list[str]
    error: list[str]
    traceback: list[str]
    wall_time_s: np.ndarray
    parameters: dict[str, np.ndarray]
    metrics: dict[str, np.ndarray]

    def row(self, case_id: str) -> dict[str, Any]:
        """One case's row as a flat mapping, keyed as the CSV columns: the case's
        ``status``, ``error``, ``wall_time_s`` [s] and ``traceback``, the parameters, and the
        metrics under :func:`metric_columns` (a run's own ``status`` as ``run_status``)."""
        i = self.case_id.index(case_id)
        out: dict[str, Any] = {"case_id": case_id, "status": self.status[i],
                               "error": self.error[i], "wall_time_s": self.wall_time_s[i],
                               "traceback": self.traceback[i]}
        out.update({k: v[i] for k, v in self.parameters.items()})
        columns = metric_columns(list(self.metrics), list(self.parameters))
        out.update({columns[k]: v[i] for k, v in self.metrics.items()})
        return out


def metric_names(records: Sequence[CaseRecord]) -> list[str]:
    """Every metric name of the records, in first-seen order."""
    names: dict[str, None] = {}
    for record in records:
        names.update(dict.fromkeys(record.metrics))
    return list(names)


def _cell(value: Any) -> Any:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    if isinstance(value, (list, tuple)):
        return json.dumps(value)
    return value


def write_csv(path: Path, records: Sequence[CaseRecord], parameter_keys: Sequence[str]) -> None:
    """Write the summary table as CSV (see the module docstring for the columns; metric
    columns named by :func:`metric_columns`, so no name appears twice)."""
    metrics = metric_names(records)
    columns = metric_columns(metrics, parameter_keys)
    header = ["case_id",
              *(_with_unit(k, k, [r.parameters.get(k) for r in records])
                for k in parameter_keys),
              "status", "error", "wall_time_s [s]",
              *(_with_unit(columns[m], m, [r.metrics.get(m) for r in records])
                for m in metrics), "traceback"]
    with replacing(path) as tmp, tmp.open("w", newline="", encoding="utf-8") as stream:
        writer = csv.writer(stream)
        writer.writerow(header)
        for r in records:
            writer.writerow([
                r.case_id,
                *(_cell(r.parameters.get(k)) for k in parameter_keys),
                r.status, r.error, _cell(r.wall_time_s),
                *(_cell(r.metrics.get(m)) for m in metrics),
                r.traceback,
            ])


def _with_unit(column: str, key: str, values: Sequence[Any]) -> str:
    """The CSV name of a column: ``column`` followed by `` [unit]`` when ``key`` gives a
    unit (:func:`key_unit`) and the values are numbers (as the HDF5 ``unit`` attribute)."""
    unit = key_unit(key)
    if unit is None or _column(values).dtype == object:
        return column
    return f"{column} [{unit}]"


def _column(values: Sequence[Any]) -> np.ndarray:
    numeric = all(
        v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)) for v in values
    )
    if numeric:
        return np.array([math.nan if v is None else float(v) for v in values], dtype=np.float64)
    return np.array(["" if v is None else str(v) for v in values], dtype=object)


#: Units by the end of a key's last name part
_SUFFIX_UNITS = (("_mps2", "m/s²"), ("_m_s", "m·s"), ("_kmh", "km/h"), ("_mps", "m/s"),
                 ("_hz", "Hz"), ("_m", "m"), ("_s", "s"))


def key_unit(key: str) -> str | None:
    """The unit a parameter's or metric's key gives by its name: ``_m``, ``_s``, ``_hz``,
    ``_mps2``, ``_kmh``, ``_mps``, ``_m_s`` (m·s, a spectral amplitude); the car-body
    peaks ``carbody_*.abs``/``.value`` are m/s²; ``None`` when the name gives none (a
    ratio such as ``derailment.max``, a count, a custom metric)."""
    name = key.rpartition(".")[2]
    if key.startswith("carbody_") and name in ("abs", "value"):
        return "m/s²"
    return next((u for suffix, u in _SUFFIX_UNITS if name.endswith(suffix)), None)


def _write_column(group: h5py.Group, name: str, values: Sequence[Any]) -> None:
    column = _column(values)
    if column.dtype == object:
        dataset = group.create_dataset(name, data=column.astype(str).tolist(),
                                       dtype=h5py.string_dtype("utf-8"))
    else:
        dataset = group.create_dataset(name, data=column)
    unit = key_unit(name)
    if unit is not None and column.dtype != object:
        dataset.attrs["unit"] = unit


def write_hdf5(path: Path, records: Sequence[CaseRecord], parameter_keys: Sequence[str],
               attrs: dict[str, Any]) -> None:
    """Write the summary table as HDF5 (see the module docstring for the layout)."""
    strings = h5py.string_dtype("utf-8")
    with replacing(path) as tmp, h5py.File(tmp, "w") as h5:
        h5.attrs["layout"] = LAYOUT
        h5.attrs["version"] = VERSION
        for key, value in attrs.items():
            h5.attrs[key] = value
        for status in STATUSES:
            h5.attrs[f"n_{status}"] = sum(r.status == status for r in records)
        for name in ("case_id", "status", "error", "traceback"):
            h5.create_dataset(name, data=[getattr(r, name) for r in records], dtype=strings)
        wall = h5.create_dataset("wall_time_s", data=np.array(
            [r.wall_time_s for r in records], dtype=np.float64))
        wall.attrs["unit"] = "s"
        params = h5.create_group("parameters", track_order=True)
        for key in parameter_keys:
            _write_column(params, key, [r.parameters.get(key) for r in records])
        metrics = h5.create_group("metrics", track_order=True)
        for name in metric_names(records):
            _write_column(metrics, name, [r.metrics.get(name) for r in records])


def write_summary(out_dir: str | Path, records: Sequence[CaseRecord],
                  parameter_keys: Sequence[str], attrs: dict[str, Any] | None = None,
                  ) -> tuple[Path, Path]:
    """Write ``summary.csv`` and ``summary.h5`` into ``out_dir``; returns their paths."""
    out = Path(out_dir)
    csv_path, h5_path = out / CSV_NAME, out / HDF5_NAME
    write_csv(csv_path, records, parameter_keys)
    write_hdf5(h5_path, records, parameter_keys, attrs or {})
    return csv_path, h5_path


def _strings(dataset: h5py.Dataset) -> list[str]:
    return [v.decode("utf-8") if isinstance(v, bytes) else str(v) for v in dataset[()]]


def _read_group(group: h5py.Group) -> dict[str, np.ndarray]:
    out = {}
    for name, dataset in group.items():
        out[name] = (np.array(_strings(dataset), dtype=object)
                     if dataset.dtype.kind in "OSU" else dataset[()])
    return out


def read_summary(path: str | Path) -> SummaryTable:
    """Read a ``summary.h5`` written by :func:`write_summary`.

    Raises
    ------
    ValueError
        The file is not a sweep summary.
    """
    with h5py.File(path, "r") as h5:
        if h5.attrs.get("layout") != LAYOUT:
            raise ValueError(f"{path}: not a sweep summary (layout {h5.attrs.get('layout')!r})")
        return SummaryTable(
            name=str(h5.attrs.get("sweep", "")),
            case_id=_strings(h5["case_id"]),
            status=_strings(h5["status"]),
            error=_strings(h5["error"]),
            traceback=_strings(h5["traceback"]),
            wall_time_s=h5["wall_time_s"][()],
            parameters=_read_group(h5["parameters"]),
            metrics=_read_group(h5["metrics"]),
        )
