"""The record of one case: what ran, how it ended, how long it took and its peak metrics.

A record is written as JSON beside the case's result file when the case ends, by the
process that ran it, and the sweep summary is assembled from the records. The JSON file is
replaced atomically, so a record on disk is always complete.
"""

from __future__ import annotations

import json
import math
import os
import uuid
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

COMPLETED = "completed"
FAILED = "failed"
PENDING = "pending"
STATUSES = (COMPLETED, FAILED, PENDING)


@dataclass(frozen=True)
class CaseRecord:
    """How one case ended.

    Attributes
    ----------
    case_id
        The case's stable id.
    parameters
        The varied dotted keys and their values.
    status
        ``"completed"``, ``"failed"`` or ``"pending"`` (not run, or interrupted).
    error
        ``"ExceptionType: message"`` of a failed case, else ``""``.
    traceback
        The formatted traceback of a failed case, else ``""``.
    wall_time_s
        Wall time of the case on its worker [s] (NaN when it did not run).
    metrics
        Flat mapping of metric names to scalars (numbers or strings).
    result
        File name of the result, relative to the case folder (``""`` when there is none).
    """

    case_id: str
    parameters: dict[str, Any]
    status: str
    error: str = ""
    traceback: str = ""
    wall_time_s: float = math.nan
    metrics: dict[str, Any] = field(default_factory=dict)
    result: str = ""

    def to_json(self) -> str:
        """JSON text of the record (NaN written as ``null``)."""
        data = asdict(self)
        if isinstance(data["wall_time_s"], float) and math.isnan(data["wall_time_s"]):
            data["wall_time_s"] = None
        data["metrics"] = {k: _json_scalar(v) for k, v in data["metrics"].items()}
        return json.dumps(data, indent=2, allow_nan=False)

    @classmethod
    def from_json(cls, text: str) -> CaseRecord:
        """Inverse of :meth:`to_json`."""
        data = json.loads(text)
        wall = data.get("wall_time_s")
        data["wall_time_s"] = math.nan if wall is None else float(wall)
        data["metrics"] = {k: math.nan if v is None else v for k, v in data["metrics"].items()}
        return cls(**data)


def _json_scalar(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def flatten_metrics(metrics: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested metric mappings as one flat mapping with dotted names.

    Numbers (numpy scalars included) become Python ``float``/``int``/``bool``, ``None`` stays
    (a metric that does not apply), lists become JSON text, other values their ``str``;
    ``{"qp": {"max": 0.4, "vehicle": 3}}`` gives ``{"qp.max": 0.4, "qp.vehicle": 3}``.
    """
    out: dict[str, Any] = {}
    for key, value in metrics.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten_metrics(value, f"{name}."))
        elif value is None or isinstance(value, (bool, str)):
            out[name] = value
        elif hasattr(value, "item") and getattr(value, "ndim", 0) == 0:
            out[name] = value.item()
        elif isinstance(value, (int, float)):
            out[name] = value
        elif isinstance(value, (list, tuple)):
            out[name] = json.dumps(value, default=str)
        else:
            out[name] = str(value)
    return out


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file and an atomic rename
    (:func:`replacing`)."""
    with replacing(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


@contextmanager
def replacing(path: Path) -> Iterator[Path]:
    """A temporary path beside ``path`` for the block to write; the file replaces ``path``
    atomically when the block ends, and is removed, leaving ``path`` as it was, when the
    block raises (Ctrl-C included).

    Every use has a name of its own (process id and a random part): a write interrupted
    while its file is still open (h5py keeps a file open while objects of it live on, e.g.
    in the traceback being handled) cannot block the next write. The block creates the
    file, so it gets the usual permissions.
    """
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:12]}.tmp")
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
