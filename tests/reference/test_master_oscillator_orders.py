"""Convergence order of every coupling scheme on the split two-mass oscillator.

Exact solution u1(t) = ½cos(2πt) + ½cos(6πt) (preCICE oscillator). The error is the largest
|u1 − exact| over 0 ≤ t ≤ 1 s; the order is the slope of log(error) against log(H) fitted over
H = 0.01, 0.005, 0.0025 s (np.polyfit). Inputs held over a step (end-of-step values, or the
start-of-step outputs for explicit schemes) give order 1; implicit schemes with inputs
interpolated linearly across the step give order 2, and so does explicit Jacobi when the
interpolation runs towards a linearly extrapolated end value (an O(H²) estimate). The
in-process subsystems integrate exactly, so the error is the coupling error alone; slopes are
asserted to ±0.1 (the fits give 1.005–1.025 and 1.997–2.001, the deviation being the
pre-asymptotic bend at the coarsest step).
The C-FMU runs use 20 Runge–Kutta sub-steps per macro step: their integration error
(≈ (H/20)⁴ω⁴ ≤ 1e-9 relative) is far below the coupling error.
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
from cosim.master.testing.systems import oscillator_exact, oscillator_fmus, oscillator_mocks

STEPS = (0.01, 0.005, 0.0025)
TIGHT = ConvergenceMeasure("absolute", 1e-11)


def error_of(system, scheme, h: float) -> tuple[float, float]:
    """Largest displacement error of mass 1 and mean iterations per step."""
    recorder, diagnostics = MemoryRecorder(), DiagnosticsRecorder()
    Execution(system, scheme, [recorder, diagnostics]).run(1.0, h)
    u1, _ = oscillator_exact(recorder.time)
    return float(np.max(np.abs(recorder.values("left.x") - u1))), diagnostics.iterations.mean()


def fitted_order(make_system, make) -> float:
    errors = [error_of(make_system(), make(), h)[0] for h in STEPS]
    return float(np.polyfit(np.log(STEPS), np.log(errors), 1)[0])


CASES = {
    "explicit jacobi": (lambda: make_scheme("jacobi"), 1),
    "explicit gauss-seidel": (lambda: make_scheme("gauss-seidel"), 1),
    "implicit jacobi": (lambda: make_scheme(
        "jacobi", True, acceleration=make_acceleration("iqn-ils"), default_measure=TIGHT), 1),
    "implicit gauss-seidel": (lambda: make_scheme(
        "gauss-seidel", True, acceleration=make_acceleration("aitken"),
        default_measure=TIGHT), 1),
    "implicit jacobi, interpolated": (lambda: make_scheme(
        "jacobi", True, acceleration=make_acceleration("newton"), default_measure=TIGHT,
        interpolate_inputs=True), 2),
    "implicit gauss-seidel, interpolated": (lambda: make_scheme(
        "gauss-seidel", True, acceleration=make_acceleration("iqn-ils"),
        default_measure=TIGHT, interpolate_inputs=True), 2),
    "explicit jacobi, extrapolated and interpolated": (lambda: make_scheme(
        "jacobi", extrapolation=1, interpolate_inputs=True), 2),
}


@pytest.mark.parametrize("case", list(CASES))
def test_every_scheme_converges_at_its_order(case):
    """Fitted slope equals the theoretical order to ±0.1 (exact in-process subsystems)."""
    make, order = CASES[case]
    assert fitted_order(oscillator_mocks, make) == pytest.approx(order, abs=0.1)


@pytest.mark.parametrize("case", ["explicit jacobi", "implicit gauss-seidel, interpolated"])
def test_orders_hold_through_real_fmus(case):
    """The same slopes with the C mass–spring FMUs through FMPy (±0.1)."""
    fmu = build_mass_spring_fmu()
    make, order = CASES[case]
    assert fitted_order(lambda: oscillator_fmus(fmu), make) == pytest.approx(order, abs=0.1)


def test_implicit_interpolated_error_is_far_below_the_held_one():
    """At H = 0.005 s the second-order scheme is > 50× more accurate than the first-order one
    (the error ratio of an O(H²) to an O(H) term with constants of order one: ≈ 1/(ωH))."""
    held, _ = error_of(oscillator_mocks(), CASES["implicit jacobi"][0](), 0.005)
    interpolated, _ = error_of(oscillator_mocks(),
                               CASES["implicit jacobi, interpolated"][0](), 0.005)
    assert interpolated * 50 < held
