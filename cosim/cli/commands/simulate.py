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


#: Defaults of the options only an implicit scheme uses (given without --implicit, they are
#: refused rather than ignored)
_IMPLICIT_DEFAULTS = {"omega": 0.5, "measure": "relative", "tol": 1e-6, "min_iter": 1,
                      "max_iter": 50, "policy": "raise"}

#: Accelerations that take --omega
_OMEGA_ACCELERATIONS = ("constant", "aitken", "iqn-ils")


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
    parser.add_argument("--omega", type=float,
                        help="relaxation factor (constant) or initial one (aitken, iqn-ils); "
                             f"default {_IMPLICIT_DEFAULTS['omega']}")
    parser.add_argument("--measure", choices=KINDS,
                        help="implicit: convergence measure "
                             f"(default {_IMPLICIT_DEFAULTS['measure']})")
    parser.add_argument("--tol", type=float, help="implicit: convergence tolerance "
                        f"(default {_IMPLICIT_DEFAULTS['tol']:g})")
    parser.add_argument("--min-iter", type=int, help="implicit: fewest iterations a step "
                        f"(default {_IMPLICIT_DEFAULTS['min_iter']})")
    parser.add_argument("--max-iter", type=int, help="implicit: most iterations a step "
                        f"(default {_IMPLICIT_DEFAULTS['max_iter']})")
    parser.add_argument("--policy", choices=POLICIES,
                        help="implicit: what to do when a step does not converge "
                             f"(default {_IMPLICIT_DEFAULTS['policy']})")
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


def _unused_options(args: argparse.Namespace) -> list[str]:
    """Options given that the chosen scheme would not use (they had been ignored)."""
    out = []
    if not args.implicit:
        given = [f"--{name.replace('_', '-')}" for name in _IMPLICIT_DEFAULTS
                 if getattr(args, name) is not None]
        if args.acceleration != "none":
            given.insert(0, "--acceleration")
        if args.step_every_iteration:
            given.append("--step-every-iteration")
        out += [f"{flag} needs --implicit" for flag in given]
    elif args.omega is not None and args.acceleration not in _OMEGA_ACCELERATIONS:
        out.append(f"--omega needs --acceleration {', '.join(_OMEGA_ACCELERATIONS)}")
    if args.order and args.scheme != "gauss-seidel":
        out.append("--order needs --scheme gauss-seidel (a Jacobi step's order changes "
                   "nothing)")
    return out


def _scheme(args: argparse.Namespace):
    problems = _unused_options(args)
    if problems:
        raise ConfigurationError(problems, "cosim simulate")
    options = {"extrapolation": args.extrapolation, "interpolate_inputs": args.interpolate}
    if args.order:
        options["order"] = [n.strip() for n in args.order.split(",")]
    if args.implicit:
        value = {name: default if getattr(args, name) is None else getattr(args, name)
                 for name, default in _IMPLICIT_DEFAULTS.items()}
        acc_options = {"omega": value["omega"]} if args.acceleration == "constant" else (
            {"omega_init": value["omega"]} if args.acceleration in _OMEGA_ACCELERATIONS
            else {})
        options.update(acceleration=make_acceleration(args.acceleration, **acc_options),
                       default_measure=ConvergenceMeasure(value["measure"], value["tol"]),
                       min_iterations=value["min_iter"], max_iterations=value["max_iter"],
                       policy=value["policy"], skip_unchanged=not args.step_every_iteration)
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
