"""Swapping the vehicle FMU: the C vertical-plane vehicle against the pythonfmu 3D vehicle on
a straight single-span bridge without earthquake."""

from __future__ import annotations

import numpy as np
import pytest
from fmu_support import (
    TrainCoupling,
    bridge_fmu,
    simply_supported_toml,
    vehicle_c_fmu,
    vehicle_fmu,
)

from cosim.fmu_build.c_vehicle import c_vehicle_parameters
from cosim.interface.connected_fmu import InterfaceFMU
from vehicle_fmu.parameters import VehicleParameters

# 30 m prestressed-concrete-like span: EI = 1.05e11 N m², 15 t/m, f1 = 4.6 Hz.
SPAN, E, I, MU = 30.0, 3.5e10, 3.0, 15000.0
H = 1e-2
SPEED = 33.33


def _midspan_history(vehicle: InterfaceFMU, beam) -> np.ndarray:
    bridge = InterfaceFMU(bridge_fmu(8), "bridge", "bridge",
                          parameters={"parameter_file": str(beam)})
    coupling = TrainCoupling([vehicle], bridge, rel_tol=1e-6)
    steps = round((SPAN + 20.5 + 4.0) / SPEED / H)
    mid = np.empty(steps)
    try:
        for n in range(steps):
            coupling.step(n * H, H)
            mid[n] = bridge.get(["deck_mid.uz"])["deck_mid.uz"]
    finally:
        bridge.close()
        vehicle.close()
    return mid


@pytest.fixture(scope="module")
def beam(tmp_path_factory):
    return simply_supported_toml(tmp_path_factory.mktemp("swap") / "beam.toml", SPAN, E, I, MU,
                                 1.0)


def _static_peak(params: VehicleParameters) -> float:
    """Largest static midspan deflection of the four axle loads over all train positions:
    the midspan influence line of a simply supported beam, c(3L² − 4c²)/(48 EI) for a load
    at distance c from the nearer support."""
    axle = params.total_mass * 9.81 / 4
    wb, bs = params.semi_wheelbase, params.bogie_semi_spacing
    offsets = np.array([0.0, 2 * wb, 2 * bs, 2 * bs + 2 * wb])
    front = np.linspace(0.0, SPAN + offsets[-1], 20001)[:, None]
    a = front - offsets[None, :]
    c = np.clip(np.minimum(a, SPAN - a), 0.0, None)
    return float((axle * c * (3 * SPAN**2 - 4 * c**2) / (48 * E * I)).sum(axis=1).max())


def test_c_vehicle_swaps_for_the_python_vehicle(beam):
    """Same masses and vertical suspension (per-side values of the 3D set lumped for the
    plane model), same start (front end 1 m before the span), 120 km/h, implicit coupling
    converged to 1e-6 of the wheel loads: the peak midspan deflections agree within 2 %
    (the acceptance bound; measured 5e-5). What differs is what the plane model leaves out
    (the 3D model's longitudinal primary stiffness acting on bogie pitch, lateral and roll
    motion) and the integrators (BDF2 against Newmark). The peak itself is the static
    influence-line peak amplified by 1.0–1.15: at α = πc/(L·ω1) = 0.12 Frýba's
    amplification of a single force is about 1.05."""
    params = VehicleParameters.load("pioneer")
    python = InterfaceFMU(vehicle_fmu(), "vehicle", "python", parameters={
        "radius": 0.0, "cant": 0.0, "s_front0": -1.0, "speed": SPEED, "approach_length": 50.0,
        "bridge_length": SPAN, "line_length": 200.0})
    c = InterfaceFMU(vehicle_c_fmu(), "vehicle", "c", parameters={
        **c_vehicle_parameters(params), "s_front0": -1.0, "speed": SPEED,
        "bridge_length": SPAN})
    peak_python = -_midspan_history(python, beam).min()
    peak_c = -_midspan_history(c, beam).min()
    assert peak_c == pytest.approx(peak_python, rel=0.02)
    assert 1.0 < peak_python / _static_peak(params) < 1.15
