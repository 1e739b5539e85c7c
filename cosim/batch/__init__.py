"""Parameter sweeps: many independent co-simulations of one base scenario, on Dask.

A sweep file (:mod:`cosim.batch.sweep`) names a base scenario and the parameters to vary;
each case gets a stable id (:mod:`cosim.batch.case_id`) and runs as one task on a Dask
cluster (:mod:`cosim.batch.execution`) inside a worker process (:mod:`cosim.batch.case`),
writing its result and record into the sweep folder (:mod:`cosim.batch.store`). The summary
table (:mod:`cosim.batch.summary`) lists every case with its parameters, status and peak
metrics; :func:`plot_summary` draws it.
"""

from cosim.batch.execution import SweepOutcome, dask_client, run_sweep
from cosim.batch.plotting import plot_summary
from cosim.batch.record import CaseRecord
from cosim.batch.summary import SummaryTable, read_summary
from cosim.batch.sweep import Case, Sweep, load_sweep

__all__ = [
    "Case",
    "CaseRecord",
    "SummaryTable",
    "Sweep",
    "SweepOutcome",
    "dask_client",
    "load_sweep",
    "plot_summary",
    "read_summary",
    "run_sweep",
]
