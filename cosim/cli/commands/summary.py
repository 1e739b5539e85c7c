"""Print the peak metrics of a run file: bridge midpoint displacements, car-body
accelerations, the largest derailment and offload factors (with vehicle, wheel and time),
the wheelsets' lateral position relative to the rails, contact-loss events, wall time,
macro steps and coupling iterations."""

from __future__ import annotations

import argparse

COMMAND = "summary"
HELP = "print the peak metrics of a run file"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run_file", metavar="OUT.h5", help="run file written by cosim run")
    parser.add_argument("--json", action="store_true", help="print JSON instead of text")


def run(args: argparse.Namespace) -> int:
    from cosim.results.metrics_store import metrics_json
    from cosim.results.reader import RunFile
    from cosim.results.summary import format_summary, run_summary

    with RunFile(args.run_file) as run_file:
        summary = run_summary(run_file)
    if args.json:
        print(metrics_json(summary, indent=2))
    else:
        print(format_summary(summary))
    return 0
