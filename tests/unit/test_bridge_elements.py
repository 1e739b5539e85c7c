"""Frame element matrices: rigid-body motions, total mass and rotary inertia, and the
Rayleigh damping of the assembled bridge."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bridge_fmu.damping import RayleighDamping
from bridge_fmu.frame_element import element_rotation_blocks, local_mass, local_stiffness
from bridge_fmu.model import BridgeModel, BridgeState
from bridge_fmu.parameters import BridgeParameters
from vehicle_fmu.contact_data import ContactPoints


def _random_frame(rng):
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


def _rigid_motions(x1, x2):
    """Six rigid-body motions (3 translations, 3 rotations about the origin) of the two
    nodes, global dofs, shape (12, 6)."""
    out = np.zeros((12, 6))
    for node, x in enumerate((x1, x2)):
        for k in range(3):
            out[6 * node + k, k] = 1.0
            rot = np.zeros(3)
            rot[k] = 1.0
            out[6 * node:6 * node + 3, 3 + k] = np.cross(rot, x)
            out[6 * node + 3 + k, 3 + k] = 1.0
    return out


def test_stiffness_has_no_strain_energy_in_rigid_motions():
    """K_G·r = 0 for the six rigid-body motions of an arbitrarily oriented element
    (relative to the stiffness scale, round-off 1e-10)."""
    rng = np.random.default_rng(0)
    frame = _random_frame(rng)
    length = 2.3
    x1 = rng.normal(size=3)
    x2 = x1 + length * frame[:, 0]
    k = local_stiffness(np.array([length]), 35e9, 14e9, 9.0, 12.0, 100.0, 30.0)[0]
    lam = element_rotation_blocks(frame[None])[0]
    kg = lam.T @ k @ lam
    r = _rigid_motions(x1, x2)
    assert np.abs(kg @ r).max() < 1e-10 * np.abs(kg).max()


def test_mass_of_translation_and_twist():
    """A unit translation carries the element mass μL in every direction, a unit twist
    about the element axis the rotary inertia j·L (consistent mass: exact)."""
    rng = np.random.default_rng(1)
    frame = _random_frame(rng)
    length, mu, jp = 1.7, 4.2e4, 5.1e5
    m = local_mass(np.array([length]), mu, jp)[0]
    lam = element_rotation_blocks(frame[None])[0]
    mg = lam.T @ m @ lam
    for d in range(3):
        t = np.zeros(12)
        t[[d, 6 + d]] = 1.0
        assert t @ mg @ t == pytest.approx(mu * length, rel=1e-12)
    twist = np.zeros(12)
    twist[3:6] = twist[9:12] = frame[:, 0]
    assert twist @ mg @ twist == pytest.approx(jp * length, rel=1e-12)


def test_rayleigh_damping_gives_target_ratios_in_free_decay():
    """Free vibration in the first vertical mode of a simply supported beam decays as
    exp(−ζωt), with ζ the Rayleigh ratio at that frequency. Newmark average acceleration has
    no numerical damping; over 5 periods with h = T/100 the measured ζ is within 1 %."""
    p = BridgeParameters.simply_supported(30.0, 30e9, 2.0, 2.0e4, max_element_length=2.0)
    damping = RayleighDamping((0.02, 0.05), (3.0, 30.0))
    model = BridgeModel(p, damping=damping)
    modes = model.modes(3)
    i = modes.first("vertical")
    f = modes.frequencies_hz[i]
    shape = modes.shapes[:, i]
    state = BridgeState(0.0, shape.copy(), 0 * shape, -((2 * math.pi * f) ** 2) * shape)
    h = 1 / f / 100
    none_pts = ContactPoints([], [], [], [], [])
    amp = []
    for _ in range(500):
        state, _ = model.step(state, h, none_pts, np.zeros((0, 3)), np.zeros(3))
        amp.append(shape @ (model.mass @ state.u))
    amp = np.array(amp)
    peaks = [amp[k] for k in range(1, len(amp) - 1) if amp[k] > amp[k - 1] and amp[k] > amp[k + 1]]
    zeta = np.log(peaks[0] / peaks[-1]) / (2 * math.pi * (len(peaks) - 1))
    assert zeta == pytest.approx(damping.ratio_at(f), rel=0.01)
    assert damping.ratio_at(3.0) == pytest.approx(0.02) and damping.ratio_at(30.0) == \
        pytest.approx(0.05)
