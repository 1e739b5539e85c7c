"""Natural modes of the bridge: frequency, dominant direction and effective mass ratios.

Effective modal mass ratios are given for ground translations east, north and up; the
dominant direction (lateral, vertical, longitudinal, torsional) is the deck-frame direction
holding the largest share of the mode's kinetic energy.
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import TYPE_CHECKING

from cosim.errors import ConfigurationError

if TYPE_CHECKING:
    from bridge_fmu.parameters import BridgeParameters

COMMAND = "modes"
HELP = "print the bridge's first natural modes"


def configure(parser: argparse.ArgumentParser) -> None:
    """Add ``-n``, ``--ec8-traffic-mass``, ``--json`` and ``--params``."""
    parser.add_argument("-n", type=int, default=10, help="number of modes (default 10)")
    parser.add_argument("--ec8-traffic-mass", action="store_true",
                        help="add the EC8 quasi-permanent traffic mass 0.3*Qk")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    parser.add_argument("--params", metavar="TOML", help="bridge parameter file "
                        "(default: the calibrated paper bridge)")


def load_parameters(path: str | None) -> BridgeParameters:
    """The bridge parameters of ``--params`` (or the paper bridge); bad files raise
    :class:`ConfigurationError`."""
    from bridge_fmu.parameters import BridgeParameters

    if path is None:
        return BridgeParameters.paper()
    try:
        return BridgeParameters.from_toml(path)
    except (OSError, ValueError) as exc:
        raise ConfigurationError([str(exc)], context=str(path)) from exc


def run(args: argparse.Namespace) -> int:
    """Compute and print the modes; returns 0."""
    from bridge_fmu.model import BridgeModel

    if args.n < 1:
        raise ConfigurationError([f"-n must be at least 1, got {args.n}"], context="modes")
    params = load_parameters(args.params)
    model = BridgeModel(params, ec8_traffic_mass=args.ec8_traffic_mass)
    if args.n > model.n_dofs:
        raise ConfigurationError([f"-n {args.n} exceeds the {model.n_dofs} dofs"], "modes")
    records = model.modes(args.n).as_records()
    if args.json:
        json.dump({"bridge": params.name, "ec8_traffic_mass": args.ec8_traffic_mass,
                   "modes": records}, sys.stdout, indent=2)
        sys.stdout.write("\n")
        return 0
    print(f"{'mode':>4} {'f [Hz]':>9}  {'direction':<12} {'M_E':>6} {'M_N':>6} {'M_U':>6}")
    for rec in records:
        m = rec["effective_mass_ratio"]
        print(f"{rec['mode']:>4} {rec['frequency_hz']:>9.4f}  {rec['direction']:<12} "
              f"{m['east']:>6.3f} {m['north']:>6.3f} {m['up']:>6.3f}")
    return 0
