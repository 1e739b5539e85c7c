"""The lateral gravitational stiffness of a wheelset on knife-edge rails, from its free
oscillation without creep forces."""

from __future__ import annotations

import numpy as np
import pytest

from vehicle_fmu.model import VehicleModel
from vehicle_fmu.parameters import VehicleParameters
from vehicle_fmu.track import Alignment


def _zero_crossings(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Times [s] where y falls through zero, interpolated linearly between samples."""
    down = np.flatnonzero((y[:-1] > 0) & (y[1:] <= 0))
    return t[down] + (t[down + 1] - t[down]) * y[down] / (y[down] - y[down + 1])


def test_a_wheelset_without_creep_oscillates_with_its_gravitational_stiffness():
    """A free wheelset (2 200 kg, no suspension) on straight rigid track with friction
    1e-9 (no creep forces) released 2 mm off centre. On knife-edge rails that stay at ±b
    its contact points do not move with it: its normal forces roll with it (φ = λy/β,
    β = b − λr0) and tilt by (1 + λ²)φ, and its load moves to the wheel nearer its centre,
    N_L − N_R = W·e/β with e = (1 + λ²)y + cφ, c = r0 − λb + 2λ²r0 (roll balance about the
    centre), so the normal forces' lateral parts −Σ(σλ + (1 + λ²)φ)N_k pull it back with

        k = λW·(2(1 + λ²) + λc/β)/β = 3 019.4 N/m

    (λ = 0.05, r0 = 0.46 m, b = 0.75 m, W = 21 582 N; the exact geometry's second derivative
    of the gap gives 3 019.43 N/m). It swings with the period
    2π·√(m_eff/k), m_eff = m + I_x(λ/β)² (the roll that follows y): measured from the zero
    crossings of 20 s (3.7 periods, steps of 5 ms: BDF2's period error (ωh)²/12 ≈ 3e-6), the
    stiffness within 0.1 % of k. With the normal forces at arms fixed to the wheelset
    (before) there was no restoring force and it stayed where it was released."""
    params = VehicleParameters.load("pioneer")
    line = Alignment.circular(np.inf, 3000.0).track(0.0)
    model = VehicleModel.free_wheelset(params, line, 1.0, 100.0, friction=1e-9)
    names = model.dof_names
    lat, roll = names.index("wheelset1.y"), names.index("wheelset1.roll")
    lam, b, r0 = model.conicity, params.contact_semi_spacing, params.wheel_radius
    beta = b - lam * r0
    rest = model.equilibrium_state()
    q = rest.q.copy()
    q[lat], q[roll] = 2e-3, lam * 2e-3 / beta
    state = model.initial_state(q, np.zeros_like(q), rest.normal_force)
    t, y = [], []
    for _ in range(4000):
        state, _ = model.step(state, 0.005)
        t.append(state.t)
        y.append(state.q[lat])
    crossings = _zero_crossings(np.array(t), np.array(y))
    assert len(crossings) >= 3, "no lateral oscillation: nothing restores the wheelset"
    period = np.mean(np.diff(crossings))
    weight = model.layout.mass.sum() * model.gravity
    lever = r0 - lam * b + 2 * lam**2 * r0
    expected = lam * weight * (2 * (1 + lam**2) + lam * lever / beta) / beta
    m_eff = model.layout.mass[0] + model.layout.inertia[0, 0] * (lam / beta) ** 2
    assert m_eff * (2 * np.pi / period) ** 2 == pytest.approx(expected, rel=1e-3)
