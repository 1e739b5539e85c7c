"""Write an HTML report of one or more run files: the figures and a summary table, in one
folder with no external assets."""

from __future__ import annotations

import argparse

COMMAND = "report"
HELP = "write an HTML report (figures and summary table) of run files"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("run_files", nargs="+", metavar="OUT.h5", help="run files")
    parser.add_argument("-o", "--output", required=True, metavar="DIR", help="output folder")


def run(args: argparse.Namespace) -> int:
    from cosim.results.report import write_report  # here: matplotlib is slow to import

    print(write_report(args.run_files, args.output))
    return 0
