"""Run a parameter sweep: every case of SWEEP.toml as an independent co-simulation on Dask.

Without --scheduler, a local cluster of worker processes (one per core, or --workers N) runs
the cases; with --scheduler tcp://host:port, the cluster behind that scheduler does (the
output folder must then be on a file system every worker sees). Results go to
OUT/cases/<case id>.h5, the summary to OUT/summary.csv and OUT/summary.h5. Running the same
sweep again runs only the cases not completed; Ctrl-C keeps every finished case.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from cosim.cli.commands import positive_int

COMMAND = "batch"
HELP = "run a parameter sweep on a local or remote Dask cluster"


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the command's arguments."""
    parser.add_argument("sweep", type=Path, metavar="SWEEP.toml", help="sweep file")
    parser.add_argument("--workers", type=positive_int, default=None, metavar="N",
                        help="worker processes of the local cluster (default: one per core)")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="address of a running Dask scheduler, e.g. tcp://host:8786")
    parser.add_argument("--out", type=Path, default=None, metavar="DIR",
                        help="output folder (default: results/<sweep name>)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    """Run the sweep; exit status 0 when every case completed, 1 when some failed."""
    from cosim.batch import load_sweep, run_sweep
    from cosim.batch.record import COMPLETED, FAILED

    if getattr(args, "verbose", 0) < 2:  # Dask's own start-up and shutdown messages
        logging.getLogger("distributed").setLevel(logging.WARNING)
    sweep = load_sweep(args.sweep)
    out = args.out if args.out is not None else Path("results") / sweep.name
    outcome = run_sweep(sweep, out, workers=args.workers, scheduler=args.scheduler,
                        progress=not args.no_progress)
    print(f"sweep {sweep.name}: {outcome.count(COMPLETED)} completed "
          f"({len(outcome.skipped)} already done), {outcome.count(FAILED)} failed, "
          f"{len(outcome.records)} cases")
    for record in outcome.records:
        if record.status == FAILED:
            print(f"  {record.case_id}: {record.error}", file=sys.stderr)
    print(f"summary: {outcome.summary_csv}\n         {outcome.summary_hdf5}")
    return 0 if outcome.count(FAILED) == 0 else 1
