"""Results of a run: the HDF5 run file (layout version 1), its metrics, summary, figures,
HTML report and run-to-run comparison. The layout is specified in ``docs/results.md``.

The names of the run file's reader, writer and summary are loaded on first use (PEP 562):
importing a light submodule such as :mod:`cosim.results.events` (a worker process of
vehicle FMUs does, for the retry records) then costs neither h5py nor SciPy's FFT, which
the summary's spectra bring (about 0.17 s at a worker's start-up, on the path to its first
step; ``docs/performance.md``).
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

from cosim.results.errors import RunFileError
from cosim.results.layout import LAYOUT_VERSION, SignalSpec, standard_signals, vehicle_group
from cosim.results.metadata import RunMetadata

if TYPE_CHECKING:
    from cosim.results.reader import RunFile, samples_written
    from cosim.results.summary import summary_metrics
    from cosim.results.writer import RunWriter

_LAZY = {"RunFile": "reader", "samples_written": "reader", "summary_metrics": "summary",
         "RunWriter": "writer"}
"""Name → submodule of the names loaded on first use."""

__all__ = [
    "LAYOUT_VERSION",
    "RunFile",
    "RunFileError",
    "RunMetadata",
    "RunWriter",
    "SignalSpec",
    "samples_written",
    "standard_signals",
    "summary_metrics",
    "vehicle_group",
]


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
