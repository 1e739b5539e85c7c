"""CSV writer: a ``time`` column [s] and one column per output named ``instance.variable``.

Real, then Integer, then Boolean outputs (Booleans as 0/1), in system order. Rows are written
as the run goes and flushed at least once per ``flush_interval`` of wall time.
"""

from __future__ import annotations

import csv
import time as wallclock
from pathlib import Path

from cosim.master.observers import Observer, output_columns
from cosim.master.variables import TYPES, VariableType


class CsvWriter(Observer):
    """Write recorded outputs to ``path`` (overwritten)."""

    def __init__(self, path: str | Path, flush_interval: float = 1.0) -> None:
        self.path = Path(path)
        self.flush_interval = flush_interval

    def started(self, system, start_time, step_size, n_steps) -> None:
        self._file = self.path.open("w", newline="", encoding="utf-8")
        self._writer = csv.writer(self._file)
        self._writer.writerow(["time", *output_columns(system)])
        self._last_flush = wallclock.monotonic()

    def recorded(self, step, time, system, diagnostics) -> None:
        row = [repr(float(time))]
        for t in TYPES:
            values = system.outputs[t]
            row += ([repr(float(v)) for v in values] if t is VariableType.REAL
                    else [str(int(v)) for v in values])
        self._writer.writerow(row)
        if wallclock.monotonic() - self._last_flush >= self.flush_interval:
            self._file.flush()
            self._last_flush = wallclock.monotonic()

    def finished(self, error) -> None:
        self._file.close()
