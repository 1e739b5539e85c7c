"""A pythonfmu FMU through the master: the stiff split with the light mass as a Python FMU.

The pythonfmu slave (fmus/test_fmus/cosim_master_mass_slave.py) integrates the light mass with
the same backward-Euler formula as the C FMU and saves its state by deep copy. With it in place
of the C mass FMU, implicit IQN-ILS coupling must give the same displacements as the all-C
run — the arithmetic is the same operation for operation, so to 1e-12 m — and therefore the
monolithic backward-Euler solution (bound of the stiff-split test, 1e-8 m).
"""

from __future__ import annotations

import numpy as np

from cosim.master.acceleration import make_acceleration
from cosim.master.convergence import ConvergenceMeasure
from cosim.master.coupling import CoupledSystem
from cosim.master.execution import Execution
from cosim.master.fmu import FmuSubsystem
from cosim.master.observers import DiagnosticsRecorder, MemoryRecorder
from cosim.master.schemes import make_scheme
from cosim.master.testing.cfmu import build_mass_spring_fmu
from cosim.master.testing.python_fmu import build_python_mass_fmu
from cosim.master.testing.systems import (
    STIFF_CONNECTIONS,
    STIFF_MASSES,
    STIFF_WALLS,
    stiff_monolithic_backward_euler,
    stiff_split_fmus,
)

K_P, H, N = 1e4, 0.1, 30
MEASURES = [ConvergenceMeasure("absolute", 1e-12, "mass.f_in", K_P),
            ConvergenceMeasure("absolute", 1e-10, "penalty.u", 1.0)]


def run(system):
    recorder, diagnostics = MemoryRecorder(), DiagnosticsRecorder()
    scheme = make_scheme("jacobi", True, acceleration=make_acceleration("iqn-ils"),
                         measures=MEASURES)
    Execution(system, scheme, [recorder, diagnostics]).run(N * H, H)
    return recorder.values("mass.x"), diagnostics.iterations


def test_python_fmu_in_an_implicit_scheme_matches_the_c_fmu_and_monolithic():
    """Bounds from the module docstring: 1e-12 m against all-C, 1e-8 m against monolithic."""
    c_fmu = build_mass_spring_fmu()
    py_fmu = build_python_mass_fmu()
    mixed = CoupledSystem(
        [FmuSubsystem(py_fmu, "mass"), FmuSubsystem(c_fmu, "penalty")], STIFF_CONNECTIONS,
        {"mass": {"m": STIFF_MASSES[0], "k_wall": STIFF_WALLS[0], "x0": 1.0},
         "penalty": {"m": STIFF_MASSES[1], "k_wall": STIFF_WALLS[1], "k_couple": K_P,
                     "method": 1}})
    x_mixed, iterations = run(mixed)
    x_c, _ = run(stiff_split_fmus(c_fmu, K_P))
    reference = stiff_monolithic_backward_euler(K_P, H, N)[:, 0]
    assert np.max(np.abs(x_mixed - x_c)) < 1e-12
    assert np.max(np.abs(x_mixed - reference)) < 1e-8
    assert iterations.mean() <= 5
