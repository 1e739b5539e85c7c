"""Write PNG figures of one or more run files, laid out like the paper's figures 3–6:
ground motion and spectra, bridge midpoint displacements of the analysis cases, the
earthquake-timing study, car-body accelerations and safety factors."""

from __future__ import annotations

import argparse
import contextlib

from cosim.results.figures import plot_runs
from cosim.results.reader import RunFile

COMMAND = "plot"
HELP = "write the figures of one or more run files"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run_files", nargs="+", metavar="OUT.h5", help="run files")
    parser.add_argument("-o", "--output", required=True, metavar="DIR", help="output folder")


def run(args: argparse.Namespace) -> int:
    with contextlib.ExitStack() as stack:
        runs = [stack.enter_context(RunFile(p)) for p in args.run_files]
        written = plot_runs(runs, args.output)
    for path in written.values():
        print(path)
    return 0
