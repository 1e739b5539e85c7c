"""Kinematic oscillation of a free wheelset: Klingel's wavelength."""

from __future__ import annotations

import numpy as np
import pytest

from vehicle_fmu.model import VehicleModel
from vehicle_fmu.parameters import VehicleParameters
from vehicle_fmu.track import Alignment


def _wavelength(creep_scale: float, friction: float) -> tuple[float, VehicleParameters]:
    params = VehicleParameters.load("pioneer")
    line = Alignment.circular(np.inf, 3000.0).track(0.0)
    v = 120 / 3.6
    model = VehicleModel.free_wheelset(params, line, v, 10.0, creep_scale=creep_scale,
                                       friction=friction)
    rest = model.equilibrium_state()
    iy = model.dof_names.index("wheelset1.y")
    q = rest.q.copy()
    q[iy] = 1e-3
    q = model.geometry.reduction @ q[model.geometry.independent]  # roll follows y
    state = model.initial_state(q, normal_force=rest.normal_force)
    h, ys, ts = 0.004, [], []
    for _ in range(400):
        state, _ = model.step(state, h)
        ys.append(state.q[iy])
        ts.append(state.t)
    y, t = np.array(ys), np.array(ts)
    i = np.flatnonzero(np.sign(y[1:]) != np.sign(y[:-1]))
    crossings = t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])
    return 2 * v * np.mean(np.diff(crossings)), params


@pytest.mark.parametrize("creep_scale", [100.0])
def test_free_wheelset_kinematic_wavelength(creep_scale):
    """Acceptance: with creep ×100 (creep forces ≫ inertia: m·ω·v/f22 ≈ 5e-4) the free
    wheelset oscillates with Klingel's Λ = 2π·sqrt(b·r0/λ) within 2 %. μ is raised so that the
    large constant spin creepage ±λ/r0 of coned wheels does not saturate the law (Klingel's
    kinematics is the linear limit). The model also carries the contact point's lateral
    velocity r0·φ̇ of the rolling wheelset (φ = λy/(b − λr0)), which lengthens Λ by
    sqrt(1 + λr0/(b − λr0)) = 1.6 %: against that corrected value it agrees within 0.3 %
    (BDF2 at h = 4 ms, ωh = 0.05: period error ~1e-4)."""
    wavelength, p = _wavelength(creep_scale, friction=1e4)
    b, r0, lam = p.contact_semi_spacing, p.wheel_radius, 0.05
    klingel = 2 * np.pi * np.sqrt(b * r0 / lam)
    assert wavelength == pytest.approx(klingel, rel=0.02)
    corrected = klingel * np.sqrt(1 + lam * r0 / (b - lam * r0))
    assert wavelength == pytest.approx(corrected, rel=3e-3)
