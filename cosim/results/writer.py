"""Writing a run file while the run goes.

:class:`RunWriter` creates the file with its metadata and status ``running``, takes the
signal declarations, then buffers appended samples in memory and writes them to chunked,
resizable datasets at least every ``flush_interval_s`` of wall time. The file is in HDF5
single-writer/multiple-reader (SWMR) mode while the run goes, so that a crash, even a
SIGKILL, leaves a file holding every sample up to the last flush, with ``status =
running``, and so that the run can be read while it goes. Before the first sample the file
is closed between declarations (HDF5 marks a file open for writing outside SWMR mode, and a
file killed in that state cannot be opened), so a run that dies while its subsystems are set
up leaves its metadata and declarations with no sample. :meth:`RunWriter.close` writes the
final status, the wall time and the metrics, also while a reader has the file open.

Legal call order: ``RunWriter(path, meta)`` → ``define``/``define_constant``/
``define_events`` (any number) → ``append``/``append_block``/``append_event`` (any number)
→ ``close`` (once). Event rows (``/events/<name>``, :mod:`cosim.results.events`) are
buffered and flushed with the samples. The writer is also a context manager: leaving the
block by an exception closes the file with status ``failed``.
"""

from __future__ import annotations

import logging
import time as _time
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from types import TracebackType

import h5py
import numpy as np

from cosim.results import layout
from cosim.results.errors import RunFileError
from cosim.results.events import EVENTS_GROUP, EventTableSpec
from cosim.results.metadata import RunMetadata, utc_now

log = logging.getLogger(__name__)

CHUNK_ROWS = 1024
"""Rows per HDF5 chunk of a time series."""

MAX_BUFFER_ROWS = 8192
"""Buffered rows that force a write even before the flush interval has passed."""


_HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


def _text(value: object) -> object:
    return value.decode("utf-8", "replace") if isinstance(value, bytes) else value


def _check_replaceable(path: Path) -> bool:
    """Refuse to write a run file over anything but a cosim run file (a scenario given as
    ``-o`` by mistake, a folder, another HDF5 file); an earlier run file of any layout
    version is replaced, and so are an empty file and an HDF5 file that does not open (a
    run killed while its file was open for writing leaves one).

    Returns whether ``path`` holds a completed run, which is kept aside until the new run
    completes (:func:`previous_run_path`)."""
    if path.is_dir():
        raise RunFileError(path, "is a folder; the run file needs a file name")
    if not path.exists() or path.stat().st_size == 0:
        return False
    try:
        with h5py.File(path, "r", locking=False) as f:
            fmt = _text(f.attrs.get("format"))
            status = _text(f.attrs.get("status"))
    except OSError:  # not HDF5, or an HDF5 file caught by a kill while open for writing
        with path.open("rb") as raw:
            if raw.read(len(_HDF5_SIGNATURE)) == _HDF5_SIGNATURE:
                return False
        fmt = status = None
    if fmt != layout.FORMAT:
        raise RunFileError(path, "exists and is not a cosim run file, so it is not "
                                 "overwritten: remove it or choose another output file")
    return status == layout.STATUS_COMPLETED


def previous_run_path(path: str | Path) -> Path:
    """Where :class:`RunWriter` keeps the completed run it replaces until the new run
    completes: ``coupled.h5`` → ``coupled.previous.h5`` in the same folder."""
    path = Path(path)
    return path.with_name(f"{path.stem}.previous{path.suffix}")


class RunWriter:
    """Writer of one run file (layout version 1).

    Parameters
    ----------
    path
        File to create; parent folders are created. An existing run file is overwritten,
        any other file is not (:class:`RunFileError`: a scenario or notes given as the
        output by mistake). A completed run in ``path`` is first moved to
        :func:`previous_run_path` and removed only when this run completes, so a run that
        fails, even at start-up, or is killed loses no completed result.
    meta
        Description of the run, stored as root attributes.
    flush_interval_s
        Longest wall time [s] between writes of buffered samples to the file.
    clock
        Wall clock [s] (``time.monotonic`` by default; tests pass a fake one).

    Raises
    ------
    RunFileError
        ``path`` is a folder, an existing file that is not a run file, or cannot be
        created (its message names the operating system's reason).
    """

    def __init__(
        self,
        path: str | Path,
        meta: RunMetadata,
        flush_interval_s: float = 1.0,
        clock: Callable[[], float] = _time.monotonic,
    ) -> None:
        if not flush_interval_s > 0:
            raise ValueError(f"flush_interval_s must be positive, not {flush_interval_s}")
        self.path = Path(path)
        self.meta = meta
        self.flush_interval_s = float(flush_interval_s)
        self._clock = clock
        self._started_at = clock()
        self._last_flush = self._started_at
        self._specs: dict[str, layout.SignalSpec] = {}
        self._buffers: dict[str, list[np.ndarray]] = {}
        self._time_buffer: list[float] = []
        self._event_specs: dict[str, EventTableSpec] = {}
        self._event_buffers: dict[str, list[tuple]] = {}
        self._event_rows: dict[str, int] = {}  # rows of each event table written
        self._rows_written = 0
        self._closed = False
        self._declared: set[str] = set()
        self._file: h5py.File | None = None  # open (in SWMR mode) from the first sample on
        self._datasets: dict[str | None, h5py.Dataset] = {}  # of _file: signals, time
        self._previous: Path | None = None
        if _check_replaceable(self.path):
            self._previous = previous_run_path(self.path)
            try:
                self.path.replace(self._previous)
            except OSError as exc:
                raise RunFileError(self.path, f"holds a completed run that cannot be kept "
                                   f"aside as {self._previous.name} ({exc})") from exc
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            created = h5py.File(self.path, "w", libver="latest")
        except OSError as exc:
            self._restore_previous()
            raise RunFileError(self.path, f"cannot be created ({exc})") from exc
        with created as f:
            attrs = f.attrs
            attrs["format"] = layout.FORMAT
            attrs["layout_version"] = layout.LAYOUT_VERSION
            attrs["status"] = layout.STATUS_RUNNING
            attrs["created_utc"] = utc_now()
            for key, value in meta.attributes().items():
                attrs[key] = value
            f.create_dataset(
                layout.TIME_DATASET,
                shape=(0,),
                maxshape=(None,),
                chunks=(CHUNK_ROWS,),
                dtype="f8",
            )
            f[layout.TIME_DATASET].attrs.update(
                unit="s", description="sample instants t_k = t0 + k*h of the analysis clock"
            )
            f.create_group(layout.SIGNALS_GROUP)

    def _declaring(self, what: str) -> h5py.File:
        """The file, opened for a declaration (closed again by the caller's ``with``).

        Without HDF5's file locking, as every later opening for writing: a reader polling the
        file while the run is set up (``samples_written``, a notebook) holds a lock that
        would make this opening fail; the reader may see a declaration half written and
        then reads nothing (``samples_written`` gives ``None``)."""
        self._refuse_declaring(what)
        return h5py.File(self.path, "r+", libver="latest", locking=False)

    def _refuse_declaring(self, what: str) -> None:
        """Raise once samples have been appended (the file is in SWMR mode) or it is closed."""
        if self._closed or self._file is not None:
            raise RunFileError(self.path, f"cannot declare {what} after the first append")

    # ------------------------------------------------------------------ declaration
    def define(
        self,
        spec: layout.SignalSpec | str,
        unit: str = "",
        description: str = "",
        columns: int | None = None,
        dtype: str = "f8",
    ) -> None:
        """Declare one time series (before the first append).

        ``spec`` is a :class:`~cosim.results.layout.SignalSpec`, or its key
        ``"<group>/<name>"`` with the other fields given as arguments.
        """
        if isinstance(spec, str):
            spec = layout.SignalSpec(spec, unit, description, columns, dtype)
        self.define_all([spec])

    def define_all(self, specs: Iterable[layout.SignalSpec]) -> None:
        """Declare several time series (the file opened once for them)."""
        specs = list(specs)
        for spec in specs:
            self._check_key(spec.key)
        if len({spec.key for spec in specs}) < len(specs):
            raise RunFileError(self.path, "a signal is declared twice in one call")
        with self._declaring("signals") as f:
            signals = f[layout.SIGNALS_GROUP]
            for spec in specs:
                ds = signals.require_group(spec.group).create_dataset(
                    spec.name,
                    shape=(0, *spec.row_shape),
                    maxshape=(None, *spec.row_shape),
                    chunks=(CHUNK_ROWS, *spec.row_shape),
                    dtype=np.dtype(spec.dtype),
                )
                ds.attrs.update(unit=spec.unit, description=spec.description,
                                kind=layout.KIND_SERIES)
        for spec in specs:
            self._specs[spec.key] = spec
            self._buffers[spec.key] = []
            self._declared.add(spec.key)

    def define_constant(self, key: str, value: object, unit: str, description: str) -> None:
        """Store a constant of a group, e.g. ``"vehicle_01/P_static"`` (8,) [N]."""
        self._check_key(key)
        group_name, _, name = key.partition("/")
        with self._declaring(repr(key)) as f:
            ds = f[layout.SIGNALS_GROUP].require_group(group_name).create_dataset(
                name, data=np.asarray(value))
            ds.attrs.update(unit=unit, description=description, kind=layout.KIND_CONSTANT)
        self._declared.add(key)

    def define_events(self, spec: EventTableSpec) -> None:
        """Declare the event table ``/events/<spec.name>`` (before the first append); it
        starts empty and grows by :meth:`append_event`."""
        self._refuse_declaring(f"events {spec.name!r}")
        if spec.name in self._event_specs:
            raise RunFileError(self.path, f"event table {spec.name!r} is declared twice")
        with self._declaring(f"events {spec.name!r}") as f:
            group = f.require_group(EVENTS_GROUP)
            ds = group.create_dataset(spec.name, shape=(0,), maxshape=(None,), chunks=(64,),
                                      dtype=spec.dtype)
            ds.attrs.update(description=spec.description,
                            fields=[name for name, _, _ in spec.fields], units=spec.units)
        self._event_specs[spec.name] = spec
        self._event_buffers[spec.name] = []
        self._event_rows[spec.name] = 0

    def _check_key(self, key: str) -> None:
        self._refuse_declaring(repr(key))
        group, sep, name = key.partition("/")
        if not (sep and group and name) or "/" in name:
            raise RunFileError(self.path, f"signal key {key!r} is not '<group>/<name>'")
        if key in self._declared:
            raise RunFileError(self.path, f"signal {key!r} is declared twice")

    # ------------------------------------------------------------------ appending
    def append(self, time_s: float, values: Mapping[str, object]) -> None:
        """Append one sample at ``time_s`` [s]; ``values`` maps every declared key to a value.

        Raises
        ------
        RunFileError
            A declared signal is missing, a key is unknown or a value has the wrong shape.
        """
        rows = {}
        self._check_keys(values)
        for key, spec in self._specs.items():
            row = layout.as_array(values[key], spec)
            if row.shape != spec.row_shape:
                raise RunFileError(
                    self.path, f"{key}: sample shape {row.shape}, declared {spec.row_shape}"
                )
            rows[key] = row[np.newaxis]
        self._buffer(np.array([float(time_s)]), rows)

    def append_block(self, times_s: np.ndarray, values: Mapping[str, object]) -> None:
        """Append m samples at once: ``times_s`` (m,), each value of shape (m, ...)."""
        times = np.asarray(times_s, dtype=float).reshape(-1)
        self._check_keys(values)
        rows = {}
        for key, spec in self._specs.items():
            block = layout.as_array(values[key], spec)
            if block.shape != (times.size, *spec.row_shape):
                raise RunFileError(
                    self.path,
                    f"{key}: block shape {block.shape}, expected {(times.size, *spec.row_shape)}",
                )
            rows[key] = block
        self._buffer(times, rows)

    def flush_due(self) -> bool:
        """Whether the next append writes the buffer to the file (``flush_interval_s`` of
        wall time has passed since the last write)."""
        return self._clock() - self._last_flush >= self.flush_interval_s

    def append_event(self, name: str, row: tuple) -> None:
        """Add one row to the declared event table ``name``; it reaches the file with the
        next flush (at the latest on :meth:`close`)."""
        if self._closed:
            raise RunFileError(self.path, "the run file is closed")
        if name not in self._event_specs:
            raise RunFileError(self.path, f"event table {name!r} is not declared")
        try:
            np.array([tuple(row)], dtype=self._event_specs[name].dtype)
        except (TypeError, ValueError) as exc:
            raise RunFileError(self.path, f"event {name!r}: bad row {row!r} ({exc})") from None
        self._event_buffers[name].append(tuple(row))

    def _check_keys(self, values: Mapping[str, object]) -> None:
        if self._closed:
            raise RunFileError(self.path, "the run file is closed")
        missing = sorted(set(self._specs) - set(values))
        unknown = sorted(set(values) - set(self._specs))
        if missing or unknown:
            parts = []
            if missing:
                parts.append(f"missing signals {missing}")
            if unknown:
                parts.append(f"undeclared signals {unknown}")
            raise RunFileError(self.path, "; ".join(parts))

    def _open_for_samples(self) -> h5py.File:
        """The file, open in SWMR mode from the first sample on."""
        if self._file is None:
            self._file = h5py.File(self.path, "r+", libver="latest", locking=False)
            self._file.swmr_mode = True
            self._datasets = {}
        return self._file

    def _sample_datasets(self, f: h5py.File) -> dict[str | None, h5py.Dataset]:
        """The signal datasets by key and the time dataset last (under ``None``), opened
        once per handle of the file: each flush resizes and writes them all, and looking
        each up by name again cost about as much as writing it."""
        if not self._datasets:
            signals = f[layout.SIGNALS_GROUP]
            self._datasets = {key: signals[key] for key in self._buffers}
            self._datasets[None] = f[layout.TIME_DATASET]
        return self._datasets

    def _buffer(self, times: np.ndarray, rows: Mapping[str, np.ndarray]) -> None:
        self._open_for_samples()
        self._time_buffer.extend(times.tolist())
        for key, block in rows.items():
            self._buffers[key].append(block)
        now = self._clock()
        overdue = now - self._last_flush >= self.flush_interval_s
        if overdue or len(self._time_buffer) >= MAX_BUFFER_ROWS:
            self.flush()

    def flush(self) -> None:
        """Write the buffered samples and events and flush the file to disk. The buffers are
        emptied only once every write succeeded, so a flush that failed (a full disk) can be
        repeated."""
        if self._file is None and not any(self._event_buffers.values()):
            self._last_flush = self._clock()
            return  # nothing appended yet: the file stays closed
        f = self._open_for_samples()
        count = len(self._time_buffer)
        if count:
            start = self._rows_written
            datasets = self._sample_datasets(f)
            for key, blocks in self._buffers.items():
                ds = datasets[key]
                ds.resize(start + count, axis=0)
                ds[start:] = np.concatenate(blocks, axis=0)
            # Time last: a reader trusts len(/time), so a torn flush never shows half a row.
            ds = datasets[None]
            ds.resize(start + count, axis=0)
            ds[start:] = self._time_buffer
            for blocks in self._buffers.values():
                blocks.clear()
            self._time_buffer.clear()
            self._rows_written += count
        self._flush_events(f)
        f.flush()
        self._last_flush = self._clock()

    def _flush_events(self, f: h5py.File) -> None:
        for name, rows in self._event_buffers.items():
            if not rows:
                continue
            ds = f[EVENTS_GROUP][name]
            start = self._event_rows[name]  # not ds.shape[0]: a failed write may have grown it
            ds.resize(start + len(rows), axis=0)
            ds[start:] = np.array(rows, dtype=self._event_specs[name].dtype)
            self._event_rows[name] += len(rows)
            rows.clear()

    @property
    def rows(self) -> int:
        """Samples appended so far (written or buffered)."""
        return self._rows_written + len(self._time_buffer)

    # ------------------------------------------------------------------ closing
    def close(
        self,
        status: str = layout.STATUS_COMPLETED,
        error: str | None = None,
        metrics: Mapping[str, object] | None = None,
        wall_time_s: float | None = None,
    ) -> None:
        """Write what is buffered, the final status, the wall time and the metrics.

        Parameters
        ----------
        status
            ``"completed"`` or ``"failed"``.
        error
            Message of the failure (stored as the root attribute ``error``).
        metrics
            Metrics to store in ``/metrics``; by default they are computed from the file
            (:func:`cosim.results.metrics.run_metrics`) for a completed run. Summaries use
            stored metrics only when their ``metrics_version`` is this release's
            (:func:`cosim.results.summary.run_summary`).
        wall_time_s
            Wall time of the run [s]; by default the time since the writer was created.
        """
        if self._closed:
            return
        if status not in (layout.STATUS_COMPLETED, layout.STATUS_FAILED):
            raise ValueError(f"final status must be 'completed' or 'failed', not {status!r}")
        elapsed = self._clock() - self._started_at if wall_time_s is None else wall_time_s
        try:
            self._close(status, error, metrics, elapsed)
        except BaseException:
            self._settle_previous(layout.STATUS_FAILED)
            raise
        self._settle_previous(status)

    def _close(self, status: str, error: str | None, metrics: Mapping[str, object] | None,
               elapsed: float) -> None:
        """:meth:`close` after its checks: flush, metrics, final attributes."""
        try:
            self.flush()
        except Exception as exc:
            self._release()
            lost = (f"the last samples could not be written ({type(exc).__name__}: {exc})")
            self._finish(layout.STATUS_FAILED, f"{error}; {lost}" if error else lost, None,
                         elapsed, quiet=True)
            raise
        self._release()
        if metrics is None and status == layout.STATUS_COMPLETED:
            from cosim.results.metrics import run_metrics
            from cosim.results.reader import RunFile

            try:
                with RunFile(self.path) as run:
                    metrics = run_metrics(run)
            except Exception as exc:
                self._finish(layout.STATUS_FAILED, "the run completed, but its metrics could "
                             f"not be computed ({type(exc).__name__}: {exc})", None, elapsed)
                raise
        text = None
        if metrics is not None:
            from cosim.results.metrics_store import metrics_json

            try:
                text = metrics_json(metrics)
            except Exception as exc:
                self._finish(layout.STATUS_FAILED, "the run completed, but its metrics could "
                             f"not be stored ({type(exc).__name__}: {exc})", None, elapsed)
                raise
        self._finish(status, error, text, elapsed)
        log.info("closed %s with status %s after %.3g s", self.path, status, elapsed)

    def _restore_previous(self) -> None:
        """Put the completed run kept aside back (this run's file could not be created)."""
        if self._previous is not None:
            self._previous.replace(self.path)
            self._previous = None

    def _settle_previous(self, status: str) -> None:
        """Remove the completed run kept aside once this run has completed (also one that an
        earlier failed run left); after a failure keep it, and say where."""
        if status == layout.STATUS_COMPLETED:  # also one kept by an earlier failed run
            previous_run_path(self.path).unlink(missing_ok=True)
        elif self._previous is not None:
            log.warning("%s did not complete; the completed run it was to replace is kept "
                        "as %s", self.path, self._previous)
        self._previous = None

    def _release(self) -> None:
        """Close the SWMR handle (after a failed write, as far as HDF5 still can)."""
        self._closed = True
        f, self._file = self._file, None
        self._datasets = {}
        if f is not None:
            try:
                f.close()
            except Exception as exc:  # a handle whose last write failed
                log.warning("%s: closing after a failed write: %s", self.path, exc)

    def _finish(self, status: str, error: str | None, metrics_text: str | None,
                elapsed: float, quiet: bool = False) -> None:
        """Write the final status, wall time, error and metrics (their JSON text) into the
        closed file.

        SWMR mode allows no new attributes, so the file is opened again; without HDF5's file
        locking, so that a reader holding the file open (a notebook following the run) does
        not make the run fail. With ``quiet`` a failure to write is logged, not raised (the
        caller raises the error that made the run fail)."""
        from cosim.results.metrics_store import store_metrics_json

        try:
            with h5py.File(self.path, "r+", libver="latest", locking=False) as f:
                f.attrs["status"] = status
                f.attrs["wall_time_s"] = float(elapsed)
                f.attrs["finished_utc"] = utc_now()
                if error is not None:
                    f.attrs["error"] = str(error)
                if metrics_text is not None:
                    store_metrics_json(f, metrics_text)
        except Exception as exc:
            if not quiet:
                raise
            log.error("%s: the final status %r could not be written either: %s", self.path,
                      status, exc)

    def __enter__(self) -> RunWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if exc is None:
            self.close(layout.STATUS_COMPLETED)
            return
        try:
            self.close(layout.STATUS_FAILED, error=f"{type(exc).__name__}: {exc}")
        except Exception:  # the run's own error is the one raised
            log.exception("%s: closing the run file after %s failed", self.path,
                          type(exc).__name__)
