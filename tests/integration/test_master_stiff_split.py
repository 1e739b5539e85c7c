"""Stiff force–displacement split through real FMUs: explicit coupling diverges, implicit holds.

A light mass (1 kg, 1 N/m wall spring) pressed by a penalty spring k_p = 1e4 N/m against a
heavy one (100 kg, 100 N/m); the penalty spring sits in the heavy body's FMU, which receives
x1 and returns the spring force on mass 1. Both FMUs integrate with backward Euler reading
their inputs as end-of-step values. Macro step H = 0.1 s, so H·sqrt(k_p/m1) = 10. Explicit
coupling lags the force by one step (the explicit step map has spectral radius 7.1 for Jacobi,
48 for Gauss–Seidel, computed by linearising the two backward-Euler updates) and diverges; the
converged implicit coupling solves, each step, the same equations as monolithic backward
Euler on the whole system (computed independently here with numpy): stable and equal to it.

Tolerance: a step is accepted when the residual is below 1e-10 m on the displacement and
1e-8 N on the force (absolute; the force measure has scale k_p and tolerance 1e-12, so the
accelerations see both quantities with comparable weight). A force error δF moves x1 by
h²/(m1 + h²·k1)·δF ≤ 0.01 m/N·δF, so one step is off by at most 1e-10 + 1e-10 m; backward
Euler does not amplify errors, so over 50 steps the displacements differ from the monolithic
ones by at most 50·2e-10 m = 1e-8 m.
"""

from __future__ import annotations

import numpy as np
import pytest

from cosim.master.acceleration import make_acceleration
from cosim.master.convergence import ConvergenceMeasure
from cosim.master.execution import Execution
from cosim.master.observers import DiagnosticsRecorder, MemoryRecorder
from cosim.master.schemes import make_scheme
from cosim.master.testing.cfmu import build_mass_spring_fmu
from cosim.master.testing.systems import stiff_monolithic_backward_euler, stiff_split_fmus

K_P = 1e4
H = 0.1
N_STEPS = 50
MEASURES = [ConvergenceMeasure("absolute", 1e-12, "mass.f_in", K_P),
            ConvergenceMeasure("absolute", 1e-10, "penalty.u", 1.0)]


def run(scheme, fmu):
    recorder, diagnostics = MemoryRecorder(), DiagnosticsRecorder()
    system = stiff_split_fmus(fmu, K_P)
    Execution(system, scheme, [recorder, diagnostics]).run(N_STEPS * H, H)
    x = np.column_stack([recorder.values("mass.x"), recorder.values("penalty.x")])
    return x, diagnostics.iterations


@pytest.fixture(scope="module")
def fmu():
    return build_mass_spring_fmu()


@pytest.fixture(scope="module")
def fmu_without_derivatives():
    return build_mass_spring_fmu(directional_derivatives=False)


def test_step_is_stiff():
    """The acceptance condition H·sqrt(k/m) ≥ 10."""
    assert H * np.sqrt(K_P / 1.0) >= 10


@pytest.mark.parametrize("scheme", ["jacobi", "gauss-seidel"])
def test_explicit_coupling_diverges(fmu, scheme):
    """Starting from 1 m, the displacement exceeds 1e10 m within 50 steps (growth by ≥ 7 per
    step in theory; 1e10 leaves a margin of many orders of magnitude)."""
    x, _ = run(make_scheme(scheme), fmu)
    assert np.max(np.abs(x[-10:])) > 1e10


@pytest.mark.parametrize(
    ("acceleration", "scheme", "derivatives"),
    [("newton", "jacobi", True), ("newton", "jacobi", False), ("newton", "gauss-seidel", True),
     ("newton", "gauss-seidel", False),
     ("iqn-ils", "jacobi", True), ("iqn-ils", "gauss-seidel", True)],
)
def test_implicit_coupling_is_stable_and_equals_monolithic_backward_euler(
        fmu, fmu_without_derivatives, acceleration, scheme, derivatives):
    """≤ 5 iterations per step on average; |x| never above the initial 1 m (backward Euler
    dissipates); equal to monolithic backward Euler to 1e-8 m (module docstring)."""
    implicit = make_scheme(scheme, True, acceleration=make_acceleration(acceleration),
                           measures=MEASURES, max_iterations=30)
    x, iterations = run(implicit, fmu if derivatives else fmu_without_derivatives)
    reference = stiff_monolithic_backward_euler(K_P, H, N_STEPS)
    assert iterations.mean() <= 5
    assert np.max(np.abs(x)) <= 1.0 + 1e-12
    assert np.max(np.abs(x - reference)) < 1e-8


def test_plain_fixed_point_iteration_does_not_converge(fmu):
    """Without acceleration the interface iteration is the explicit step map repeated (its
    spectral radius is far above one): it diverges and the 'raise' policy stops the run."""
    from cosim.errors import ConvergenceError

    implicit = make_scheme("jacobi", True, measures=MEASURES, max_iterations=20)
    with pytest.raises(ConvergenceError, match="step 1"):
        run(implicit, fmu)
