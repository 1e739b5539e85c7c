"""Run one analysis case of a scenario file and write its HDF5 run file.

The case is the scenario's ``scenario.case`` unless ``--case`` says otherwise:
``train-only`` (i, no earthquake), ``ec8-mass`` (ii, the bridge alone with the EC8 traffic
mass 0.3·Qk under the earthquake) or ``coupled`` (iii). ``--set table.key=value`` replaces
scenario values (TOML syntax for the value; a bare word is a string), e.g.
``--set train.vehicles=5 --set earthquake.start_s=3.11``; ``--unset table.key`` puts an
optional value back at its default (``--unset solver.duration_s``: the whole crossing).
Read the result with ``cosim summary OUT.h5``.
"""

from __future__ import annotations

import argparse
import sys
import tomllib
from pathlib import Path
from typing import Any

from cosim.errors import ConfigurationError
from cosim.scenario.config import CASES, SOLVERS, Scenario, load_scenario

COMMAND = "run"
HELP = "run one case of a scenario file (co-simulation or monolithic) into an HDF5 run file"


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the arguments of ``cosim run``."""
    parser.add_argument("scenario", type=Path, help="scenario TOML file (see examples/)")
    parser.add_argument("--solver", choices=SOLVERS,
                        help="co-simulation or monolithic (default: the scenario's solver.kind)")
    parser.add_argument("--case", choices=CASES, help="analysis case (default: the scenario's)")
    parser.add_argument("-o", "--output", type=Path,
                        help="run file (default: <output.directory>/<name>_<case>.h5)")
    add_override_arguments(parser)
    parser.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None,
                        help="progress bar (default: when standard error is a terminal)")


def add_override_arguments(parser: argparse.ArgumentParser) -> None:
    """``--set KEY=VALUE`` and ``--unset KEY`` (both repeatable), read by
    :func:`apply_overrides`."""
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY=VALUE", help="replace a scenario value (repeatable)")
    parser.add_argument("--unset", dest="unset", action="append", default=[], metavar="KEY",
                        help="put a scenario value back at its default, e.g. "
                             "solver.duration_s (repeatable)")


def apply_overrides(scenario: Scenario, args: argparse.Namespace) -> Scenario:
    """The scenario with the command line's ``--set`` values and ``--unset`` keys."""
    overrides = dict(parse_override(text) for text in args.overrides)
    if not overrides and not args.unset:
        return scenario
    return scenario.with_overrides(overrides, unset=[key.strip() for key in args.unset])


def parse_override(text: str) -> tuple[str, Any]:
    """``"train.vehicles=5"`` → ``("train.vehicles", 5)``; the value in TOML syntax, or a
    string when it is not a TOML value."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or "." not in key:
        raise ConfigurationError([f"--set {text!r}: expected table.key=value"], "cosim run")
    try:
        value = tomllib.loads(f"value = {raw.strip()}")["value"]
    except tomllib.TOMLDecodeError:
        value = raw.strip()
    if isinstance(value, list):
        value = tuple(value)
    return key, value


def run(args: argparse.Namespace) -> int:
    """Load the scenario, apply the overrides, run the case, print where the file is."""
    from cosim.study.run import run_scenario  # here: the solvers take a second to import

    scenario = apply_overrides(load_scenario(args.scenario), args)
    case = args.case or scenario.scenario.case
    out = args.output or Path(scenario.output.directory) / f"{scenario.scenario.name}_{case}.h5"
    progress = sys.stderr.isatty() if args.progress is None else args.progress
    run_scenario(scenario, out, case=case, solver=args.solver, progress=progress,
                 base_dir=args.scenario.resolve().parent)
    print(f"{scenario.scenario.name} ({case}): run file {out}; read it with "
          f"'cosim summary {out}'")
    return 0
