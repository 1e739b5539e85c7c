"""Co-simulate a system of FMI 2.0 co-simulation FMUs described in TOML or SSP.

The system file lists the FMUs, their start values and the connections (see docs/master.md).
Results go to an HDF5 file (``.h5``: outputs, units, per-step diagnostics, status) or a CSV
file (``.csv``: a ``time`` column and one column per output named ``instance.variable``).
"""

from __future__ import annotations

import argparse
import sys
from contextlib import ExitStack
from pathlib import Path

from cosim.errors import ConfigurationError
from cosim.master.acceleration import make_acceleration
from cosim.master.convergence import KINDS, ConvergenceMeasure
from cosim.master.coupling import CoupledSystem
from cosim.master.csv_writer import CsvWriter
from cosim.master.execution import Execution
from cosim.master.hdf5_recorder import HDF5Recorder
from cosim.master.loading import instantiate_fmus, load_system
from cosim.master.observers import ProgressBar
from cosim.master.retry import DiscardRetry
from cosim.master.schemes import POLICIES, make_scheme

COMMAND = "simulate"
HELP = "co-simulate FMUs described by a TOML, .ssd or .ssp system file"


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``cosim simulate``."""
    parser.add_argument("system", type=Path, help="system description (.toml, .ssd or .ssp)")
    parser.add_argument("--start", type=float, default=0.0, help="start time [s] (default 0)")
    parser.add_argument("--stop", type=float, required=True, help="stop time [s]")
    parser.add_argument("--step", type=float, required=True, help="macro step [s]")
    parser.add_argument("--scheme", choices=("jacobi", "gauss-seidel"), default="jacobi")
    parser.add_argument("--order", help="Gauss–Seidel order: comma-separated instance names "
                        "(default: from the connection graph)")
    parser.add_argument("--implicit", action="store_true",
                        help="iterate every macro step with rollback until converged")
    parser.add_argument("--acceleration", default="none",
                        choices=("none", "constant", "aitken", "iqn-ils", "newton"))
    parser.add_argument("--omega", type=float, default=0.5,
                        help="relaxation factor (constant) or initial one (aitken, iqn-ils)")
    parser.add_argument("--measure", choices=KINDS, default="relative",
                        help="convergence measure (default relative)")
    parser.add_argument("--tol", type=float, default=1e-6, help="convergence tolerance")
    parser.add_argument("--min-iter", type=int, default=1)
    parser.add_argument("--max-iter", type=int, default=50)
    parser.add_argument("--policy", choices=POLICIES, default="raise",
                        help="what to do when a step does not converge")
    parser.add_argument("--min-step", type=float, default=None, metavar="H_MIN",
                        help="retry a step an FMU rejects (fmi2Discard) with halved macro "
                             "steps down to H_MIN [s]; default: a rejected step stops the run")
    parser.add_argument("--extrapolation", type=int, choices=(0, 1, 2), default=0,
                        help="order of the input extrapolation (explicit schemes, predictor)")
    parser.add_argument("--interpolate", action="store_true",
                        help="interpolate inputs across the step where FMUs support it")
    parser.add_argument("--step-every-iteration", action="store_true",
                        help="implicit: step every FMU in every iteration, also one whose "
                        "inputs did not change (for FMUs that are not a function of their "
                        "restored state and inputs)")
    parser.add_argument("--tolerate-warnings", action="store_true",
                        help="log fmi2Warning and go on (default: any status but fmi2OK stops)")
    parser.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                        help="progress bar (default: when standard error is a terminal)")
    parser.add_argument("-o", "--output", type=Path, required=True,
                        help="results file (.h5 or .csv)")


def _scheme(args: argparse.Namespace):
    options = {"extrapolation": args.extrapolation, "interpolate_inputs": args.interpolate}
    if args.order:
        options["order"] = [n.strip() for n in args.order.split(",")]
    if args.implicit:
        acc_options = {"omega": args.omega} if args.acceleration == "constant" else (
            {"omega_init": args.omega} if args.acceleration in ("aitken", "iqn-ils") else {})
        options.update(acceleration=make_acceleration(args.acceleration, **acc_options),
                       default_measure=ConvergenceMeasure(args.measure, args.tol),
                       min_iterations=args.min_iter, max_iterations=args.max_iter,
                       policy=args.policy, skip_unchanged=not args.step_every_iteration)
    elif args.acceleration != "none" or args.step_every_iteration:
        flag = "--acceleration" if args.acceleration != "none" else "--step-every-iteration"
        raise ConfigurationError([f"{flag} needs --implicit"], "cosim simulate")
    return make_scheme(args.scheme, args.implicit, **options)


def run(args: argparse.Namespace) -> int:
    """Load, validate and run the system; write the results file."""
    suffix = args.output.suffix.lower()
    if suffix not in (".h5", ".hdf5", ".csv"):
        raise ConfigurationError([f"output {args.output}: use .h5 or .csv"], "cosim simulate")
    with ExitStack() as resources:
        description = load_system(args.system, resources)
        subsystems = instantiate_fmus(description, args.tolerate_warnings)
        system = CoupledSystem(subsystems, description.connections,
                               {c.name: c.start_values for c in description.components},
                               context=str(args.system))
        recorder = CsvWriter(args.output) if suffix == ".csv" else HDF5Recorder(args.output)
        observers = [recorder]
        progress = sys.stderr.isatty() if args.progress is None else args.progress
        if progress:
            observers.append(ProgressBar(desc=description.name))
        discard = DiscardRetry(args.min_step) if args.min_step is not None else None
        summary = Execution(system, _scheme(args), observers, discard=discard).run(
            args.stop, args.step, args.start)
    print(f"{description.name}: {summary.n_steps} steps to t = {summary.stop_time:g} s; "
          f"results in {args.output}")
    return 0
