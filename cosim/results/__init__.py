"""Results of a run: the HDF5 run file (layout version 1), its metrics, summary, figures,
HTML report and run-to-run comparison. The layout is specified in ``docs/results.md``."""

from cosim.results.errors import RunFileError
from cosim.results.layout import LAYOUT_VERSION, SignalSpec, standard_signals, vehicle_group
from cosim.results.metadata import RunMetadata
from cosim.results.reader import RunFile, samples_written
from cosim.results.summary import summary_metrics
from cosim.results.writer import RunWriter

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
