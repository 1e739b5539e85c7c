"""Co-simulation of the train on the bridge (the master with the bridge and vehicle slave
classes in-process) against the monolithic solver of the same physics, at equal macro step.

Two vehicles fully on the deck (fronts 60 m and 35 m past the bridge start), 0.4 s at
H = 10 ms, straight and curved deck, with and without ground motion. Implicit Gauss–Seidel is
converged to 1e-10 of each coupled quantity's scale (100 kN, 1 mm, 0.1 m/s, 10 m/s²); the
monolithic solver to 1e-10 of the static wheel load. Both then solve the same discrete
equations: the differences are bounded by the tolerances times the sensitivity of the
signals, far below the acceptance bounds of 0.5 % (midspan displacements) and 1 % (every
wheel's P and Q) of the peaks; the tests also assert the much tighter 1e-8.
"""

from __future__ import annotations

import numpy as np
import pytest

from cosim.monolithic.comparison import (
    cosimulate,
    implicit_gauss_seidel,
    relative_error,
    simulate_monolithic,
)
from cosim.monolithic.train_setup import (
    TrainOnBridge,
    harmonic_ground_motion,
    no_ground_motion,
)

H, STEPS = 0.01, 40
EQUAL_STEP_BOUND = 1e-8




def _check_equal(cosim, mono) -> None:
    errors = relative_error(cosim, mono)
    assert errors["mid_vertical"] <= min(5e-3, EQUAL_STEP_BOUND), errors
    assert errors["mid_radial"] <= min(5e-3, EQUAL_STEP_BOUND), errors
    assert errors["wheel_p"] <= min(1e-2, EQUAL_STEP_BOUND), errors
    assert errors["wheel_q"] <= min(1e-2, EQUAL_STEP_BOUND), errors


@pytest.mark.parametrize("curved", [False, True], ids=["straight", "curved"])
@pytest.mark.parametrize("shaking", [False, True], ids=["no-earthquake", "earthquake"])
def test_implicit_cosimulation_equals_monolithic(curved, shaking, tmp_path):
    """Bounds in the module docstring. Sanity: all 16 wheels are loaded (P > 50 kN) and the
    deck moves (midspan vertical peak above 0.1 mm; radial above 1 mm under
    the ground motion)."""
    ground = harmonic_ground_motion if shaking else no_ground_motion
    case = TrainOnBridge(curved=curved, ground_acc=ground, work_dir=tmp_path)
    mono = simulate_monolithic(case.monolithic(), H, STEPS)
    cosim = cosimulate(case, implicit_gauss_seidel(), H, STEPS)
    assert np.all(mono.wheel_p > 5e4)
    assert np.max(np.abs(mono.mid_vertical)) > 1e-4
    if shaking:
        assert np.max(np.abs(mono.mid_radial)) > 1e-3
    _check_equal(cosim, mono)


def test_hertz_contact_implicit_is_stable_and_equals_monolithic():
    """Hertzian contact at the rigid-contact macro step (10 ms), curved deck, ground motion:
    the implicit co-simulation stays bounded and equals the monolithic solution (bounds of
    the module docstring); sanity: P stays within 0.5..1.5 of its static value (no blow-up,
    no loss of contact under this moderate input)."""
    case = TrainOnBridge(contact="hertz", ground_acc=harmonic_ground_motion)
    mono = simulate_monolithic(case.monolithic(), H, STEPS)
    cosim = cosimulate(case, implicit_gauss_seidel(), H, STEPS)
    static = mono.wheel_p[0]
    assert np.all(cosim.wheel_p > 0.5 * static) and np.all(cosim.wheel_p < 1.5 * static)
    _check_equal(cosim, mono)


@pytest.mark.parametrize("s_front0", [2.0, 205.0], ids=["entering", "leaving"])
def test_implicit_cosimulation_equals_monolithic_while_wheels_enter_or_leave(s_front0):
    """The first vehicle's front 2 m past the bridge start (its wheels and the second
    vehicle's coming onto the deck) or 205 m past it (the first vehicle's wheels leaving the
    207 m deck): the set of wheels on the bridge changes during the 0.4 s, and the two
    solvers still agree to the bounds of the module docstring (the contact map and the
    vehicles' on-bridge switch are the same on both sides)."""
    case = TrainOnBridge(s_front0=s_front0, ground_acc=harmonic_ground_motion)
    system = case.monolithic()
    on = [int(system.contacts.at(t).active.sum()) for t in (0.0, H * STEPS)]
    assert on[0] != on[1], on
    mono = simulate_monolithic(system, H, STEPS)
    cosim = cosimulate(case, implicit_gauss_seidel(), H, STEPS)
    _check_equal(cosim, mono)
