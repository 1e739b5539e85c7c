"""Reading a run file: time, signals, units, root attributes and stored metrics.

:class:`RunFile` checks that the file is a cosim run file of a layout version it knows and
raises :class:`~cosim.results.errors.RunFileError` otherwise. A run file left ``running`` by
a crash is opened in SWMR read mode, which tolerates the open-for-writing flag a killed
writer leaves behind; every sample up to the writer's last flush is there.
"""

from __future__ import annotations

import time
import tomllib
from pathlib import Path
from types import TracebackType

import h5py
import numpy as np

from cosim.results import layout
from cosim.results.errors import RunFileError
from cosim.results.events import (
    CONTACT_LOSS,
    EVENTS_GROUP,
    RETRIES,
    ContactLossEvent,
    RetryEvent,
)
from cosim.results.metrics_store import read_metrics

#: The ``format`` attribute of the results files of ``cosim simulate``
#: (:data:`cosim.master.hdf5_recorder.FORMAT`)
_SIMULATE_FORMAT = "cosim-master"


#: Plain opens of a file found truncated, and the wait between them [s]: a file a writer
#: extends can be caught shorter than its superblock says for a moment
TRUNCATION_TRIES, TRUNCATION_WAIT_S = 4, 0.02


def _open_unless_truncated(path: Path, error: OSError) -> h5py.File | None:
    """After a plain open found ``path`` shorter than HDF5 wrote it: the file, if another
    try opens it; ``None`` (try as a SWMR reader) if it grows meanwhile, as a file a writer
    extends does; a :class:`RunFileError` if it stays as it was: a partial copy or a full
    disk, which a SWMR reader would open and then retry its reads of for good."""
    size = path.stat().st_size
    for _ in range(TRUNCATION_TRIES - 1):
        time.sleep(TRUNCATION_WAIT_S)
        try:
            return h5py.File(path, "r", locking=False)
        except OSError as again:
            if "truncated file" not in str(again) or path.stat().st_size != size:
                return None
    raise RunFileError(path, f"is truncated ({error}): a partial copy or a full disk; the "
                       "samples cannot be read") from None


def _open(path: Path) -> h5py.File:
    """Open a run file for reading: plainly, else (a file a writer holds, or killed, in SWMR
    mode) as a SWMR reader. Without HDF5's file locking, as the writer opens it: HDF5 refuses
    to open one file twice in a process with different locking, and a reader's lock is of no
    use to a writer that takes none. (In one process HDF5 also refuses to open for writing a
    file that process holds open for reading: a reader kept open in the writer's process
    between its declarations makes the next one fail; after the first sample it does not.)"""
    if not path.is_file():
        raise RunFileError(path, "no such file")
    try:
        return h5py.File(path, "r", locking=False)
    except OSError as plain_error:
        if "truncated file" in str(plain_error):
            opened = _open_unless_truncated(path, plain_error)
            if opened is not None:
                return opened
        try:
            return h5py.File(path, "r", swmr=True, locking=False)
        except OSError:
            hint = (" (a writer killed while it had the file open outside SWMR mode: "
                    "`h5clear -s` clears the flag)" if "already open for write"
                    in str(plain_error) else "")
            raise RunFileError(path, f"not an HDF5 file ({plain_error}){hint}") from None


class RunFile:
    """A run file opened for reading (layout version 1).

    Each dataset is looked up once per reader: to read further into a run still going,
    open a new reader.

    Parameters
    ----------
    path
        The run file.

    Raises
    ------
    RunFileError
        The file does not exist, is not HDF5, is not a cosim run file, or has a layout version
        this version of cosim does not read.
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._file = _open(self.path)
        try:
            self._check()
        except RunFileError:
            self._file.close()
            raise
        self._time = self._file[layout.TIME_DATASET]
        self._entries: dict[str, tuple[h5py.Dataset, object] | None] = {}

    def _check(self) -> None:
        attrs = self._file.attrs
        fmt = attrs.get("format")
        if isinstance(fmt, bytes):
            fmt = fmt.decode("utf-8", "replace")
        if fmt == _SIMULATE_FORMAT:
            raise RunFileError(self.path, "is a results file of `cosim simulate` (a column "
                               "per FMU variable), not a run of a scenario: read it with "
                               "cosim.master.hdf5_recorder.read_results(path), or have "
                               "`cosim simulate -o OUT.csv` write CSV")
        if fmt != layout.FORMAT:
            raise RunFileError(self.path, f"not a cosim run file (root attribute format = {fmt!r})")
        version = attrs.get("layout_version")
        if isinstance(version, np.generic):
            version = version.item()
        if version != layout.LAYOUT_VERSION:
            raise RunFileError(
                self.path,
                f"run-file layout version {version!r} is not supported "
                f"(this cosim reads version {layout.LAYOUT_VERSION})",
            )
        if layout.TIME_DATASET not in self._file or layout.SIGNALS_GROUP not in self._file:
            raise RunFileError(self.path, "run file without /time or /signals")

    # ------------------------------------------------------------------ attributes
    @property
    def attrs(self) -> dict[str, object]:
        """All root attributes, as plain Python values."""
        out = {}
        for key, value in self._file.attrs.items():
            out[key] = value.item() if isinstance(value, np.generic) else value
        return out

    def attr(self, key: str, default: object = None) -> object:
        """One root attribute, or ``default`` when it is absent."""
        value = self._file.attrs.get(key, default)
        return value.item() if isinstance(value, np.generic) else value

    @property
    def status(self) -> str:
        return str(self.attr("status", "unknown"))

    @property
    def record_label(self) -> str:
        label = str(self.attr("record_label", ""))
        if self.attr("record_synthetic", False) and "synthetic" not in label.lower():
            label = f"synthetic {label}".strip()
        return label

    @property
    def step_s(self) -> float:
        return float(self.attr("step_s", float("nan")))

    def scenario(self) -> dict:
        """The tables of the scenario the run was made of (``{}`` when the file has none or
        it is not TOML)."""
        try:
            return tomllib.loads(str(self.attr("scenario_toml", "")))
        except tomllib.TOMLDecodeError:
            return {}

    @property
    def case(self) -> str:
        """Analysis case (``train-only``, ``ec8-mass``, ``coupled``), or ``""``."""
        case = self.attr("case", "")
        if not case:
            case = self.scenario().get("scenario", {}).get("case", "")
        return str(case)

    @property
    def earthquake_start_s(self) -> float | None:
        """Earthquake start [s] relative to the first vehicle entering; ``None`` for case (i)
        and when not recorded."""
        if self.case == "train-only":
            return None
        value = self.attr("earthquake_start_s")
        if value is None:
            value = self.scenario().get("earthquake", {}).get("start_s")
        return None if value is None else float(value)

    # ------------------------------------------------------------------ data
    @property
    def time(self) -> np.ndarray:
        """Sample instants [s], shape (n,)."""
        return self._time[...]

    @property
    def samples(self) -> int:
        return int(self._time.shape[0])

    def _entry(self, key: str) -> tuple[h5py.Dataset, object] | None:
        """``/signals/<key>`` and its ``kind`` attribute (None: no dataset there), looked
        up once per reader: the metrics of a run ask of each signal whether it is there,
        then read it (two lookups and two attribute reads a signal, before)."""
        entries = self._entries
        if key not in entries:
            ds = self._file[layout.SIGNALS_GROUP].get(key)
            entries[key] = ((ds, ds.attrs.get("kind")) if isinstance(ds, h5py.Dataset)
                            else None)
        return entries[key]

    def _dataset(self, key: str, kind: str | None = None) -> h5py.Dataset:
        """``/signals/<key>``, of ``kind`` when given; :class:`RunFileError` if there is
        none, or it is of another kind."""
        entry = self._entry(key)
        if entry is None:
            raise RunFileError(self.path, f"no signal {key!r}")
        if kind is not None and entry[1] != kind:
            raise RunFileError(self.path, f"{key!r} is a constant, not a time series"
                               if kind == layout.KIND_SERIES else f"{key!r} is not a constant")
        return entry[0]

    def has(self, key: str) -> bool:
        """True when ``/signals/<key>`` is a time series of this file."""
        entry = self._entry(key)
        return entry is not None and entry[1] == layout.KIND_SERIES

    def signal(self, key: str) -> np.ndarray:
        """Time series ``"<group>/<name>"``, shape (n,) or (n, k), trimmed to ``len(time)``."""
        return self._dataset(key, layout.KIND_SERIES)[: self.samples]

    def constant(self, key: str) -> np.ndarray:
        """Constant ``"<group>/<name>"`` (e.g. ``"vehicle_01/P_static"``)."""
        return self._dataset(key, layout.KIND_CONSTANT)[...]

    def unit(self, key: str) -> str:
        return str(self._dataset(key).attrs.get("unit", ""))

    def description(self, key: str) -> str:
        return str(self._dataset(key).attrs.get("description", ""))

    def signal_keys(self) -> list[str]:
        """Keys of every time series, sorted."""
        keys: list[str] = []

        def visit(name: str, obj: object) -> None:
            if isinstance(obj, h5py.Dataset) and obj.attrs.get("kind") == layout.KIND_SERIES:
                keys.append(name)

        self._file[layout.SIGNALS_GROUP].visititems(visit)
        return sorted(keys)

    def groups(self) -> list[str]:
        return sorted(self._file[layout.SIGNALS_GROUP].keys())

    def vehicle_groups(self) -> list[str]:
        """Vehicle groups ``vehicle_01``, ... present in the file, in order."""
        return [g for g in self.groups() if layout.is_vehicle_group(g)]

    def event_tables(self) -> list[str]:
        """Names of the event tables ``/events/<name>`` of the file, sorted (none in a file
        written without them)."""
        group = self._file.get(EVENTS_GROUP)
        return sorted(group.keys()) if isinstance(group, h5py.Group) else []

    def events(self, name: str) -> np.ndarray | None:
        """Event table ``/events/<name>`` as a structured array (one row per event), or
        ``None`` when the file has no such table."""
        ds = self._file.get(f"{EVENTS_GROUP}/{name}")
        return ds[...] if isinstance(ds, h5py.Dataset) else None

    def contact_loss_events(self) -> list[ContactLossEvent] | None:
        """Losses of contact found while the run went under the rigid-contact assumption
        (``solver.on_contact_loss``), in the order found; ``None`` when the run did not
        watch for them (Hertz contact, no vehicles, a file written before the table)."""
        rows = self.events(CONTACT_LOSS)
        return None if rows is None else [ContactLossEvent.from_row(r) for r in rows]

    def retry_events(self) -> list[RetryEvent] | None:
        """Macro-step attempts a subsystem rejected (fmi2Discard) and that were retried with
        smaller steps (``solver.retry_min_step_s``), in the order taken; ``None`` when the
        run had no retry policy (the monolithic solver, retries off, an older file)."""
        rows = self.events(RETRIES)
        return None if rows is None else [RetryEvent.from_row(r) for r in rows]

    def metrics(self) -> dict | None:
        """The metrics stored at the end of the run, or ``None``."""
        return read_metrics(self._file)

    # ------------------------------------------------------------------ lifetime
    def close(self) -> None:
        self._file.close()

    def __enter__(self) -> RunFile:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()


def samples_written(path: str | Path) -> int | None:
    """Samples a reader sees in the run file at ``path`` now (up to the writer's last
    flush), or ``None`` while it is not readable as a run file (not created yet, or being
    created): for watching a run as it goes, from another process than the writer's (in
    the writer's own process HDF5 refuses the writer's next opening of the file while this
    has it open)."""
    try:
        with RunFile(path) as run:
            return run.samples
    except (RunFileError, OSError, KeyError):  # also a file caught between two writes
        return None
