"""Storing the metrics of a run in its file: ``/metrics``, attribute ``json``.

The metrics are a nested mapping of plain values (numbers, strings, booleans, ``None``,
lists); they are stored as one JSON text so that every tool reads them back unchanged.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path

import h5py
import numpy as np

from cosim.results import layout


def _plain(value: object) -> object:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"cannot store {type(value).__name__} in the metrics")


def _finite(value: object) -> object:
    """``value`` with every NaN or infinite float replaced by ``None`` (strict JSON)."""
    if isinstance(value, float):
        return value if np.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    return value


def metrics_json(metrics: Mapping[str, object], indent: int | None = None) -> str:
    """The metrics as strict JSON text: NumPy values become plain ones, NaN becomes null."""
    plain = json.loads(json.dumps(metrics, default=_plain))
    return json.dumps(_finite(plain), allow_nan=False, indent=indent)


def write_metrics(path: str | Path, metrics: Mapping[str, object]) -> None:
    """Write (or replace) ``/metrics`` of a closed run file."""
    text = metrics_json(metrics)  # before opening: metrics that cannot be stored change nothing
    with h5py.File(path, "r+", libver="latest", locking=False) as f:
        store_metrics_json(f, text)


def store_metrics_json(f: h5py.File, text: str) -> None:
    """Write (or replace) ``/metrics`` of a run file open for writing (not in SWMR mode) from
    the metrics' JSON text (:func:`metrics_json`)."""
    if layout.METRICS_GROUP in f:
        del f[layout.METRICS_GROUP]
    group = f.create_group(layout.METRICS_GROUP)
    group.attrs["json"] = text
    group.attrs["description"] = "metrics of the run; see docs/results.md"


def read_metrics(f: h5py.File) -> dict | None:
    """The stored metrics of an open run file, or ``None`` when there are none."""
    group = f.get(layout.METRICS_GROUP)
    if group is None or "json" not in group.attrs:
        return None
    return json.loads(group.attrs["json"])
