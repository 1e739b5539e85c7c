"""Compare two run files signal by signal: for each signal in both, the largest absolute
difference, that difference relative to the peak of the first (reference) run, and its
time. Runs on different time grids are compared after linear interpolation of the second
onto the first, which the output states."""

from __future__ import annotations

import argparse

COMMAND = "compare"
HELP = "compare the signals of two run files"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("reference", metavar="A.h5", help="reference run file")
    parser.add_argument("other", metavar="B.h5", help="run file compared with the reference")
    parser.add_argument("--json", action="store_true", help="print JSON instead of text")


def run(args: argparse.Namespace) -> int:
    from cosim.results.compare import compare_runs, format_comparison
    from cosim.results.metrics_store import metrics_json
    from cosim.results.reader import RunFile

    with RunFile(args.reference) as a, RunFile(args.other) as b:
        result = compare_runs(a, b)
    print(metrics_json(result, indent=2) if args.json else format_comparison(result))
    return 0
