"""Check a vehicle or bridge FMU against the wheel–rail contact interface
(``docs/interface.md``) before running a study with it.

For a vehicle FMU (``train.vehicle_fmu``), after the model-description check a trial run
on rigid, motionless rails (:mod:`cosim.interface.trial`) checks that its outputs stay
finite, that its contact points move at the speed set, that every wheel presses on its rail,
and that a restored state reproduces the steps after it. ``--mapping`` gives the names and
units of an FMU that does not use the interface's own (``docs/interface.md`` §7). Every
problem is listed; the exit status is 2 when there is one.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from cosim.errors import ConfigurationError

COMMAND = "check-fmu"
HELP = "check a vehicle or bridge FMU against the contact interface (and try a vehicle)"


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``cosim check-fmu``."""
    parser.add_argument("fmu", type=Path, help="the .fmu file")
    parser.add_argument("--kind", choices=("vehicle", "bridge"), default="vehicle",
                        help="the interface to check against (default vehicle)")
    parser.add_argument("--mapping", type=Path, metavar="NAMES.toml",
                        help="names and units of the FMU's variables (docs/interface.md §7)")
    parser.add_argument("--no-trial", dest="trial", action="store_false",
                        help="check the model description only (vehicle: no trial run)")


def _mapping(path: Path | None):
    from cosim.interface.mapping import InterfaceMapping

    if path is None:
        return InterfaceMapping()
    try:
        return InterfaceMapping.load(path)
    except ConfigurationError as exc:
        raise ConfigurationError(exc.problems, f"--mapping {path}: not a mapping file") from None


def _print_trial(trial) -> None:
    loads = trial.wheel_loads_n
    print(f"trial on rigid, motionless rails: {trial.steps} steps of {trial.step_s * 1e3:g} ms")
    if trial.set_parameters:
        print("  parameters set: " + ", ".join(f"{k} = {v:g}"
                                                for k, v in trial.set_parameters.items()))
    if trial.offsets_m.size:
        print("  contact points behind the front end [m]: "
              + " ".join(f"{x:.3f}" for x in trial.offsets_m))
        print(f"  running speed of the contact points: {trial.speed_mps:.4f} m/s")
    if loads.size:
        print(f"  wheel loads −Fz: {loads.min() / 1e3:.2f} … {loads.max() / 1e3:.2f} kN, in all "
              f"{loads.sum() / 1e3:.2f} kN (normal to the rails: on a canted curve more than "
              "the weight)")
    print(f"  restored state replays its steps: {trial.replay}; "
          f"deserialised state: {trial.serialised_replay}")


def run(args: argparse.Namespace) -> int:
    """Check the FMU, try a vehicle, print what was found; exit 2 on any problem."""
    from cosim.interface.checking import check_fmu

    if not args.fmu.is_file():
        raise ConfigurationError([f"no such file {args.fmu}"], "cosim check-fmu")
    mapping = _mapping(args.mapping)
    md = check_fmu(args.fmu, args.kind, mapping)
    cs = md.coSimulation
    print(f"{args.fmu}: conforms to the {args.kind} contact interface "
          f"(FMI {md.fmiVersion} co-simulation, model {cs.modelIdentifier}; get/set state: "
          f"{'yes' if cs.canGetAndSetFMUstate else 'no'}, serialise state: "
          f"{'yes' if cs.canSerializeFMUstate else 'no'})")
    if args.kind != "vehicle" or not args.trial:
        return 0
    from cosim.interface.trial import trial_vehicle

    trial = trial_vehicle(args.fmu, mapping, model_description=md)
    _print_trial(trial)
    if trial.problems:
        raise ConfigurationError(trial.problems, f"{args.fmu}: the trial run found")
    print("the trial passed")
    return 0
