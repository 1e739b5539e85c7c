"""HDF5 recorder: results written as the run goes, readable after a crash or an error.

Layout (``format_version`` 1; see docs/master.md)::

    /                      attrs: format = "cosim-master", format_version = 1,
                                  status = "running" | "completed" | "failed", error (message),
                                  start_time [s], step_size [s], system
    /time                  (n,) float64, attrs: units = "s"
    /outputs/real          (n, n_real) float64, attrs: names, units
    /outputs/integer       (n, n_int) int32, attrs: names
    /outputs/boolean       (n, n_bool) int8, attrs: names
                           (a type without outputs: an empty (0, 0) dataset)
    /diagnostics/step          (m,) int64     macro step index (1-based)
    /diagnostics/iterations    (m,) int32
    /diagnostics/converged     (m,) int8
    /diagnostics/outcome       (m,) bytes (S16) explicit | converged | warned | accepted
    /diagnostics/residual      (m,) float64   largest final convergence-measure value
    /diagnostics/seconds       (m, n_subsystems) float64, attrs: subsystems, units = "s"
    /diagnostics/substeps      (m,) int32     accepted pieces of the step (1 unless retried)
    /retries/step              (r,) int64     macro step of each rejected attempt
    /retries/time              (r,) float64   its start time [s]
    /retries/step_size         (r,) float64   its step size [s]
    /retries/subsystem         (r,) int32     index of the rejecting subsystem, attrs: subsystems

Rows are buffered and appended to chunked, resizable datasets; the file is written in SWMR
mode (single writer, multiple readers), so it is consistent on disk at every moment, and is
flushed at least once per ``flush_interval`` of wall time (1 s by default) and at the end.
Outputs are appended before the times, so ``len(/time)`` rows are always complete.
``status`` stays ``running`` until the run ends, so a file left by a killed process says so;
SWMR allows no attribute change, so the final status is written after closing, by reopening.
"""

from __future__ import annotations

import time as wallclock
from pathlib import Path

import h5py
import numpy as np

from cosim.master.observers import Observer
from cosim.master.variables import VariableType

FORMAT = "cosim-master"
FORMAT_VERSION = 1
_KINDS = {VariableType.REAL: ("real", np.float64), VariableType.INTEGER: ("integer", np.int32),
          VariableType.BOOLEAN: ("boolean", np.int8)}


class HDF5Recorder(Observer):
    """Write the outputs and per-step diagnostics to ``path`` (overwritten)."""

    def __init__(self, path: str | Path, flush_interval: float = 1.0, chunk_rows: int = 256):
        self.path = Path(path)
        self.flush_interval = flush_interval
        self.chunk_rows = chunk_rows

    def _dataset(self, group, name: str, width: int | None, dtype) -> h5py.Dataset:
        if width == 0:  # nothing of this type: a fixed empty dataset
            return group.create_dataset(name, shape=(0, 0), dtype=dtype)
        shape = (0,) if width is None else (0, width)
        maxshape = (None,) if width is None else (None, width)
        chunks = (self.chunk_rows,) if width is None else (self.chunk_rows, max(width, 1))
        return group.create_dataset(name, shape=shape, maxshape=maxshape, dtype=dtype,
                                    chunks=chunks)

    def started(self, system, start_time, step_size, n_steps) -> None:
        self.file = h5py.File(self.path, "w", libver="latest")
        f = self.file
        f.attrs.update(format=FORMAT, format_version=FORMAT_VERSION, status="running",
                       error="", start_time=start_time, step_size=step_size,
                       system=",".join(s.name for s in system.subsystems))
        self.time = self._dataset(f, "time", None, np.float64)
        self.time.attrs["units"] = "s"
        outputs = f.create_group("outputs")
        self.outputs = {}
        for kind, (name, dtype) in _KINDS.items():
            names = system.output_names[kind]
            ds = self._dataset(outputs, name, len(names), dtype)
            ds.attrs["names"] = np.array(names, dtype=h5py.string_dtype())
            if kind is VariableType.REAL:
                units = [system.subsystems[system.index[r.split(".", 1)[0]]]
                         .variables[r.split(".", 1)[1]].unit for r in names]
                ds.attrs["units"] = np.array(units, dtype=h5py.string_dtype())
            self.outputs[kind] = ds
        d = f.create_group("diagnostics")
        n_sub = len(system.subsystems)
        self.diag = {
            "step": self._dataset(d, "step", None, np.int64),
            "iterations": self._dataset(d, "iterations", None, np.int32),
            "converged": self._dataset(d, "converged", None, np.int8),
            "outcome": self._dataset(d, "outcome", None, "S16"),
            "residual": self._dataset(d, "residual", None, np.float64),
            "seconds": self._dataset(d, "seconds", n_sub, np.float64),
            "substeps": self._dataset(d, "substeps", None, np.int32),
        }
        names = np.array([s.name for s in system.subsystems], dtype=h5py.string_dtype())
        self.diag["seconds"].attrs["subsystems"] = names
        self.diag["seconds"].attrs["units"] = "s"
        r = f.create_group("retries")
        self.retries = {"step": self._dataset(r, "step", None, np.int64),
                        "time": self._dataset(r, "time", None, np.float64),
                        "step_size": self._dataset(r, "step_size", None, np.float64),
                        "subsystem": self._dataset(r, "subsystem", None, np.int32)}
        self.retries["time"].attrs["units"] = "s"
        self.retries["step_size"].attrs["units"] = "s"
        self.retries["subsystem"].attrs["subsystems"] = names
        self._index = dict(system.index)
        self._rows: list = []
        self._diag_rows: list = []
        self._retry_rows: list = []
        f.swmr_mode = True
        self._last_flush = wallclock.monotonic()

    def recorded(self, step, time, system, diagnostics) -> None:
        self._rows.append((time, *(system.outputs[k].copy() for k in _KINDS)))
        if diagnostics is not None:
            residual = max(diagnostics.residuals) if diagnostics.residuals else np.nan
            self._diag_rows.append((diagnostics.step, diagnostics.iterations,
                                    int(diagnostics.converged), diagnostics.outcome, residual,
                                    diagnostics.seconds, diagnostics.substeps))
            self._retry_rows.extend((diagnostics.step, t, h, self._index.get(name, -1))
                                    for t, h, name in diagnostics.retries)
        if wallclock.monotonic() - self._last_flush >= self.flush_interval:
            self.flush()

    @staticmethod
    def _append(ds: h5py.Dataset, rows) -> None:
        if ds.ndim == 2 and ds.shape[1] == 0:
            return
        rows = np.asarray(rows)
        n = ds.shape[0]
        ds.resize(n + len(rows), axis=0)
        ds[n:] = rows

    def flush(self) -> None:
        """Append the buffered rows and flush the file to disk."""
        if self._diag_rows:
            columns = list(zip(*self._diag_rows, strict=True))
            for name, col in zip(self.diag, columns, strict=True):
                data = (np.array(col, dtype="S16") if name == "outcome"
                        else np.array(col).reshape(len(col), -1) if name == "seconds"
                        else np.array(col))
                self._append(self.diag[name], data)
            self._diag_rows = []
        if self._retry_rows:
            for name, col in zip(self.retries, zip(*self._retry_rows, strict=True),
                                 strict=True):
                self._append(self.retries[name], np.array(col))
            self._retry_rows = []
        if self._rows:  # times last: every row below len(/time) is complete
            columns = list(zip(*self._rows, strict=True))
            for k, col in zip(_KINDS, columns[1:], strict=True):
                self._append(self.outputs[k], np.array(col).reshape(len(self._rows), -1))
            self._append(self.time, np.array(columns[0]))
            self._rows = []
        self.file.flush()
        self._last_flush = wallclock.monotonic()

    def finished(self, error: BaseException | None) -> None:
        """Write the buffered rows, close the file and stamp its final ``status``.

        ``completed`` only when the run ended without ``error`` and the final flush worked;
        otherwise ``failed``, with ``error`` as the message and, when the final flush failed
        too, ``final flush failed: …`` after it. A flush error is raised after the stamp.
        """
        flush_error = None
        try:
            self.flush()
        except BaseException as exc:
            flush_error = exc
            raise
        finally:
            self.file.close()
            messages = [_message(error)] if error is not None else []
            if flush_error is not None:
                messages.append(f"final flush failed: {_message(flush_error)}")
            with h5py.File(self.path, "r+", libver="latest") as f:
                f.attrs["status"] = "failed" if messages else "completed"
                f.attrs["error"] = "; ".join(messages)


def _message(error: BaseException) -> str:
    """The text of ``error``, or its type name when it has none."""
    return str(error) or type(error).__name__


def open_results(path: str | Path) -> h5py.File:
    """Open a recorder file for reading, also one a killed run left open for writing.

    A file whose writer died in SWMR mode is still marked as being written; HDF5 then opens
    it only as a SWMR reader, which this function falls back to.
    """
    try:
        return h5py.File(path, "r")
    except OSError:
        return h5py.File(path, "r", swmr=True)


def read_results(path: str | Path) -> dict:
    """Read a recorder file, also one a killed run left.

    Returns ``time`` (n,), ``columns`` (name → (n,) array), ``status``, ``error``,
    ``iterations`` and ``outcome`` (per macro step) and, where the file has them, ``retries``
    as a list of ``(step, time [s], step size [s], instance)``. Only the ``n = len(/time)``
    complete rows are returned.
    """
    with open_results(path) as f:
        if f.attrs.get("format") != FORMAT:
            raise ValueError(f"{path}: not a {FORMAT} results file")
        time = f["time"][:]
        n = len(time)
        out = {"time": time, "status": str(f.attrs["status"]),
               "error": str(f.attrs["error"]), "columns": {}}
        for name, _ in _KINDS.values():
            ds = f["outputs"][name]
            for k, col in enumerate(ds.attrs["names"]):
                out["columns"][str(col)] = ds[:n, k]
        m = max(n - 1, 0)
        out["iterations"] = f["diagnostics/iterations"][:m]
        out["outcome"] = [o.decode() if isinstance(o, bytes) else str(o)
                          for o in f["diagnostics/outcome"][:m]]
        out["retries"] = []
        if "retries" in f:
            g = f["retries"]
            names = [str(s) for s in g["subsystem"].attrs["subsystems"]]
            out["retries"] = [(int(s), float(t), float(h), names[i] if i >= 0 else "")
                              for s, t, h, i in zip(g["step"][:], g["time"][:],
                                                    g["step_size"][:], g["subsystem"][:],
                                                    strict=True)]
        return out
