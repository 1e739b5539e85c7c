"""Run the paper's study of a scenario: case (i) train without earthquake, (ii) bridge alone
with the EC8 traffic mass under the earthquake, (iii) train and bridge coupled under the
earthquake, and the earthquake-timing study (starts 0.54, 3.11 and 5.67 s after the first
vehicle enters the bridge); then write the figures and the HTML report.

Results go to ``--out`` (default ``results/<name>``): run files in ``runs/``, the figures
``fig3``–``fig6`` and ``report.html`` at the top. ``--set table.key=value`` replaces
scenario values for every run (e.g. ``--set solver.step_s=0.005``), ``--unset table.key``
puts one back at its default.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from cosim.cli.commands import positive_int
from cosim.cli.commands.run import add_override_arguments, apply_overrides
from cosim.scenario.config import TIMING_STARTS_S, load_scenario

COMMAND = "study"
HELP = "run cases i-iii and the earthquake-timing study of a scenario, write figures and report"


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``cosim study``."""
    parser.add_argument("scenario", type=Path, help="scenario TOML file (e.g. examples/paper.toml)")
    parser.add_argument("--out", type=Path, help="results folder (default: results/<name>)")
    parser.add_argument("--workers", type=positive_int, default=1, metavar="N",
                        help="runs in parallel processes, at least 1 (default 1)")
    parser.add_argument("--starts", type=float, nargs="+", default=list(TIMING_STARTS_S),
                        metavar="S", help="earthquake start times of the timing study [s]")
    add_override_arguments(parser)
    parser.add_argument("--resume", action="store_true",
                        help="keep the runs completed earlier in --out with the same scenario, "
                             "case, solver and cosim version; run the others")
    parser.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                        help="progress bars (default: when standard error is a terminal)")


def run(args: argparse.Namespace) -> int:
    """Run the study and print where the results are."""
    from cosim.study.study import run_study  # here: the solvers take a second to import

    scenario = apply_overrides(load_scenario(args.scenario), args)
    out = args.out or Path(scenario.output.directory) / scenario.scenario.name
    progress = sys.stderr.isatty() if args.progress is None else args.progress
    started = time.perf_counter()
    outcome = run_study(scenario, out, base_dir=args.scenario.resolve().parent,
                        workers=args.workers, starts_s=tuple(args.starts), progress=progress,
                        resume=args.resume)
    for path in outcome.completed:
        print(f"run file  {path}")
    for path, error in outcome.failures:
        print(f"FAILED    {path}: {error}")
    if outcome.report is not None:
        for png in sorted(outcome.report.parent.glob("*.png")):
            print(f"figure    {png}")
        print(f"report    {outcome.report}")
    print(f"study of {scenario.scenario.name}: {len(outcome.completed)} of "
          f"{len(outcome.run_files)} runs completed in {time.perf_counter() - started:.0f} s")
    return 1 if outcome.failures else 0
