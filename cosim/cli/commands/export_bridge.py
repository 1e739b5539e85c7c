"""Write the bridge finite-element model (nodes, elements with section and material
properties, masses, restraints, rigid offsets, units) as JSON, to rebuild it elsewhere."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from cosim.cli.commands.modes import load_parameters
from cosim.errors import ConfigurationError

COMMAND = "export-bridge"
HELP = "write the bridge FE model as JSON"


def configure(parser: argparse.ArgumentParser) -> None:
    """Add ``--json FILE`` and ``--params``."""
    parser.add_argument("--json", required=True, metavar="FILE", help="output file")
    parser.add_argument("--params", metavar="TOML", help="bridge parameter file "
                        "(default: the calibrated paper bridge)")


def run(args: argparse.Namespace) -> int:
    """Build the mesh and write its description; returns 0."""
    from bridge_fmu.export import describe_model
    from bridge_fmu.mesh import build_mesh

    params = load_parameters(args.params)
    data = describe_model(params, build_mesh(params))
    path = Path(args.json)
    try:
        path.write_text(json.dumps(data, indent=1))
    except OSError as exc:
        raise ConfigurationError([f"cannot write {path}: {exc}"], context=COMMAND) from exc
    return 0
