"""Describe a railway vehicle model: degrees of freedom, masses, static wheel loads and the
natural frequencies of its suspension modes (linearised on rigid straight track, wheelsets
held by the rails)."""

from __future__ import annotations

import argparse
import json

import numpy as np

from cosim.errors import ConfigurationError

COMMAND = "vehicle-info"
HELP = "DOF, masses, static wheel loads and natural modes of a vehicle model"


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--vehicle", default="pioneer",
        help="parameter set name (in vehicle_fmu/data) or path to a TOML file (default pioneer)",
    )
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")


def vehicle_summary(name_or_path: str) -> dict:
    """The summary printed by ``cosim vehicle-info`` as a JSON-ready dictionary."""
    from vehicle_fmu.model import VehicleModel
    from vehicle_fmu.modes import suspension_modes
    from vehicle_fmu.parameters import VehicleParameters
    from vehicle_fmu.track import Alignment

    try:
        params = VehicleParameters.load(name_or_path)
    except ValueError as exc:
        raise ConfigurationError([str(exc)], "vehicle-info") from exc
    straight = Alignment.circular(np.inf, 1000.0).track(0.0)
    model = VehicleModel(params, straight, 33.33, 100.0)
    loads = model.static_wheel_loads
    return {
        "vehicle": params.name,
        "dof": model.n_dof,
        "dof_names": list(model.dof_names),
        "mass_kg": {
            "car_body": params.car_mass,
            "bogie": params.bogie_mass,
            "wheelset": params.wheelset_mass,
            "total": params.total_mass,
        },
        "weight_N": params.total_mass * model.gravity,
        "static_wheel_loads_N": [float(x) for x in loads],
        "modes": [
            {"name": m.name, "frequency_hz": round(m.frequency_hz, 4)}
            for m in suspension_modes(params, model.gravity)
        ],
        "modes_condition": "linearised on rigid straight track, wheelsets held by the rails",
    }


def run(args: argparse.Namespace) -> int:
    summary = vehicle_summary(args.vehicle)
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    mass = summary["mass_kg"]
    print(f"vehicle {summary['vehicle']}: {summary['dof']} degrees of freedom")
    print(f"  masses [kg]: car body {mass['car_body']:.0f}, bogie {mass['bogie']:.0f}, "
          f"wheelset {mass['wheelset']:.0f}, total {mass['total']:.0f}")
    loads = ", ".join(f"{x / 1e3:.2f}" for x in summary["static_wheel_loads_N"])
    print(f"  static wheel loads [kN]: {loads}")
    print(f"  natural modes ({summary['modes_condition']}):")
    for mode in summary["modes"]:
        print(f"    {mode['frequency_hz']:8.3f} Hz  {mode['name']}")
    return 0
