"""The co-simulation through the real FMUs (FMPy): bridge FMU with 16 slots, two vehicle
FMUs, the in-process ground source; implicit Gauss–Seidel at 1e-10 equals the monolithic
solution at the same macro step.

Curved deck, harmonic ground motion, 10 steps of 10 ms. Both solve the same discrete
equations, so the differences are bounded by the tolerances (1e-8 of each signal's peak, as in
``test_monolithic_cosim.py``, far inside the acceptance bounds 0.5 % and 1 %)."""

from __future__ import annotations

import numpy as np
from fmu_support import bridge_fmu, vehicle_fmu

from cosim.monolithic.comparison import (
    cosimulate,
    implicit_gauss_seidel,
    relative_error,
    simulate_monolithic,
)
from cosim.monolithic.train_setup import TrainOnBridge, harmonic_ground_motion

H, STEPS = 0.01, 10


def test_fmu_cosimulation_equals_monolithic():
    """Bounds in the module docstring; sanity: the deck moves by more than 0.1 mm."""
    case = TrainOnBridge(ground_acc=harmonic_ground_motion)
    system = case.coupled_fmus(bridge_fmu(16), vehicle_fmu())
    cosim = cosimulate(case, implicit_gauss_seidel(), H, STEPS, system=system)
    mono = simulate_monolithic(case.monolithic(), H, STEPS)
    assert np.max(np.abs(mono.mid_vertical)) > 1e-4
    errors = relative_error(cosim, mono)
    assert 0.0 < max(errors.values()) <= 1e-8, errors
