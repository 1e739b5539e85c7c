"""Write PNG figures of one or more run files, laid out like the paper's figures 3–6:
ground motion and spectra, bridge midpoint displacements of the analysis cases, the
earthquake-timing study, car-body accelerations and safety factors.

Given the ``summary.h5`` of a sweep (``cosim batch``), draws each metric against each swept
parameter instead."""

from __future__ import annotations

import argparse
import contextlib

from cosim.errors import ConfigurationError

COMMAND = "plot"
HELP = "write the figures of one or more run files"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run_files", nargs="+", metavar="OUT.h5",
                        help="run files, or a sweep's summary.h5")
    parser.add_argument("-o", "--output", required=True, metavar="DIR", help="output folder")


def _is_sweep_summary(path: str) -> bool:
    import h5py

    from cosim.batch.summary import LAYOUT

    try:
        with h5py.File(path, "r") as f:
            return f.attrs.get("layout") == LAYOUT
    except OSError:
        return False


def run(args: argparse.Namespace) -> int:
    from cosim.results.figures import plot_runs  # here: matplotlib is slow to import
    from cosim.results.reader import RunFile

    summaries = [p for p in args.run_files if _is_sweep_summary(p)]
    if summaries:
        from cosim.batch import plot_summary

        if len(summaries) != len(args.run_files):
            raise ConfigurationError(["give either run files or one sweep summary"], "plot")
        for summary in summaries:
            for path in plot_summary(summary, args.output):
                print(path)
        return 0
    with contextlib.ExitStack() as stack:
        runs = [stack.enter_context(RunFile(p)) for p in args.run_files]
        written = plot_runs(runs, args.output)
    for path in written.values():
        print(path)
    return 0
