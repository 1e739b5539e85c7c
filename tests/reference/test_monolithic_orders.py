"""Convergence order of the coupled solution with the macro step, against a monolithic
reference at a step eight times finer than the finest macro step.

Two vehicles on the curved deck under a smooth three-component ground motion, 0.16 s,
macro steps 20, 10, 5 ms, reference 0.625 ms. Both integrators (bridge Newmark average
acceleration, vehicle BDF2) are second order, and converged implicit coupling with the
end-of-step input convention solves the monolithic discrete equations, so its error falls as
H²: the fitted log–log slope of the midspan displacements must be at least 1.7 (second order
with the pre-asymptotic spread of three points; measured about 1.9). At much finer steps a
first-order term takes over: the deck starts at rest with zero acceleration under the
suddenly applied train weight, an initial acceleration inconsistent with the loads, whose
error Newmark average acceleration (free of numerical damping) carries along at O(H); it is
the same for every solver (``docs/coupling-accuracy.md``). Explicit Gauss–Seidel
passes the bridge the vehicles' forces computed with the rail motion of the previous step:
a lag of one step, first order. Its wheel-force errors are larger than implicit coupling's at
every step, and the fitted slope of its Q error lies between 0.6 and 1.3 (first order,
measured about 0.9; a Q of the wrong sign on one side gives errors of about 2 at every step
and a slope near 0).
"""

from __future__ import annotations

import numpy as np
import pytest

from cosim.master import make_scheme
from cosim.monolithic.comparison import (
    cosimulate,
    implicit_gauss_seidel,
    relative_error,
    simulate_monolithic,
)
from cosim.monolithic.train_setup import TrainOnBridge, harmonic_ground_motion

DURATION = 0.16
STEPS = (0.02, 0.01, 0.005)
REFINEMENT = 8



@pytest.fixture(scope="module")
def errors() -> dict[str, list[dict[str, float]]]:
    case = TrainOnBridge(ground_acc=harmonic_ground_motion)
    h_ref = STEPS[-1] / REFINEMENT
    reference = simulate_monolithic(case.monolithic(), h_ref, round(DURATION / h_ref))
    out: dict[str, list[dict[str, float]]] = {"implicit": [], "explicit": []}
    for h in STEPS:
        n, stride = round(DURATION / h), round(h / h_ref)
        implicit = implicit_gauss_seidel(1e-10)
        explicit = make_scheme("gauss-seidel", False)
        coarse = reference.every(stride)
        out["implicit"].append(relative_error(cosimulate(case, implicit, h, n), coarse))
        out["explicit"].append(relative_error(cosimulate(case, explicit, h, n), coarse))
    return out


def _slope(values: list[float]) -> float:
    return float(np.polyfit(np.log(STEPS), np.log(values), 1)[0])


@pytest.mark.parametrize("signal", ["mid_vertical", "mid_radial"])
def test_implicit_coupling_converges_at_second_order(errors, signal):
    """Fitted slope ≥ 1.7 (module docstring). On the midspan displacements this is the
    integrators' order (explicit coupling converges about as fast there); the coupling
    error itself is tested against the monolithic solution at the same step
    (``tests/integration/test_monolithic_cosim.py``)."""
    slope = _slope([e[signal] for e in errors["implicit"]])
    assert slope >= 1.7, (signal, slope, errors["implicit"])


def test_explicit_coupling_has_the_larger_first_order_force_error(errors):
    """Explicit wheel-force errors exceed implicit ones at every step; its Q error falls
    with a fitted slope between 0.6 and 1.3 (module docstring)."""
    for imp, exp in zip(errors["implicit"], errors["explicit"], strict=True):
        assert exp["wheel_p"] > imp["wheel_p"] and exp["wheel_q"] > imp["wheel_q"]
    slope = _slope([e["wheel_q"] for e in errors["explicit"]])
    assert 0.6 <= slope <= 1.3, (slope, errors["explicit"])
