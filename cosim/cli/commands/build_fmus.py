"""Build the bridge, vehicle and C vehicle FMUs (bridge.fmu, vehicle.fmu, vehicle_c.fmu).

FMUs whose sources have not changed since the last build are left as they are; --force
rebuilds them. The default folder fmus/build/ is not committed.
"""

from __future__ import annotations

import argparse

from cosim.errors import ConfigurationError
from cosim.paths import DEFAULT_FMU_DIR

COMMAND = "build-fmus"
HELP = "build bridge.fmu, vehicle.fmu and vehicle_c.fmu"


def configure(parser: argparse.ArgumentParser) -> None:
    """Add the ``build-fmus`` arguments."""
    parser.add_argument("--out", default=str(DEFAULT_FMU_DIR),
                        help=f"destination folder (default {DEFAULT_FMU_DIR})")
    parser.add_argument("--contacts", type=int, default=80, metavar="N",
                        help="contact slots of the bridge FMU (default 80 = 10 vehicles x 8)")
    parser.add_argument("--force", action="store_true", help="rebuild even when up to date")


def run(args: argparse.Namespace) -> int:
    """Build the FMUs and print one line per FMU."""
    from cosim.fmu_build import build_all  # pythonfmu and FMPy only when building

    if args.contacts < 1:
        raise ConfigurationError([f"--contacts must be at least 1, got {args.contacts}"])
    for report in build_all(args.out, n_contacts=args.contacts, force=args.force):
        state = "built" if report.rebuilt else "up to date"
        print(f"{report.path}: {state}")
    return 0
