"""Straight rigid track without excitation: the static state persists; seismic loads balance."""

from __future__ import annotations

import numpy as np
import pytest

from vehicle_fmu.model import VehicleModel
from vehicle_fmu.parameters import VehicleParameters
from vehicle_fmu.track import Alignment


@pytest.fixture(scope="module")
def model() -> VehicleModel:
    line = Alignment.circular(np.inf, 3000.0).track(0.0)
    return VehicleModel(VehicleParameters.load("pioneer"), line, 120 / 3.6, 100.0)


def test_no_drift_over_ten_seconds(model):
    """Acceptance: 10 s at 120 km/h (h = 5 ms, 2 000 BDF2 steps): every coordinate stays
    within 1e-10 m (or rad) of the static equilibrium. Measured: 2e-18 m, the round-off of
    the equilibrium; the bound is the largest offset the equilibrium's remaining force
    residual (1e-5 N, its convergence tolerance) could produce on the softest suspension
    stiffness (secondary 160 kN/m: 6e-11 m), so a drift of any physical origin fails."""
    state = model.equilibrium_state()
    start = state.q.copy()
    worst = 0.0
    for _ in range(2000):
        state, _ = model.step(state, 0.005)
        worst = max(worst, float(np.max(np.abs(state.q - start))))
    assert state.t == pytest.approx(10.0)
    assert worst < 1e-10


def test_seismic_load_is_carried_by_the_rails(model):
    """Eq. (7): under a three-component ground acceleration the rails must supply, at every
    step, Σ m_i·(q̈_i + R_Tᵀa_g − R_Tᵀg) over the bodies' translations less the traction force
    on the car body (all frames coincide on straight track; suspension forces are internal).
    Checked to 1e-6 of the weight after 0.4 s of shaking at 2 Hz (east 2, north 1, up 1 m/s²)
    along a track heading north-east."""
    line = Alignment.circular(np.inf, 3000.0, azimuth0=np.pi / 4).track(0.0)
    m = VehicleModel(model.params, line, 120 / 3.6, 100.0)
    state = m.equilibrium_state()
    rot = line.frame([100.0])[0]
    lay = m.layout
    h = 0.005
    for k in range(1, 81):
        t = k * h
        acc = np.array([2.0, 1.0, 1.0]) * np.sin(2 * np.pi * 2.0 * t)
        state, forces = m.step(state, h, ground_acc=acc)
    total = np.zeros(3)
    for b in range(lay.n_bodies):
        idx = [lay.slot_of(b, s) for s in ("x", "y", "z")]
        total += lay.mass[b] * (state.qdd[idx] + rot.T @ acc - rot.T @ [0.0, 0.0, -9.81])
    ix = m.dof_names.index("car.x")
    total[0] += m.params.traction_stiffness * state.q[ix] + m.params.traction_damping * state.qd[ix]
    weight = lay.mass.sum() * 9.81
    np.testing.assert_allclose(-forces.total, total, atol=1e-6 * weight)
    assert np.max(np.abs(forces.floor_acceleration)) > 0.1  # the shaking is felt
