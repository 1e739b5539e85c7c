"""Bounce and pitch of the car body: hand calculation, and resonance under rail motion."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cosim.cli import main
from vehicle_fmu.contact_data import RailKinematics
from vehicle_fmu.model import VehicleModel
from vehicle_fmu.modes import suspension_modes
from vehicle_fmu.parameters import VehicleParameters
from vehicle_fmu.track import Alignment


@pytest.fixture(scope="module")
def params() -> VehicleParameters:
    return VehicleParameters.load("pioneer")


def _two_stage(mass_upper, mass_lower, k_upper, k_lower, c_upper=0.0, c_lower=0.0):
    """Matrices of the two-stage suspension: upper mass on k_upper over lower mass on k_lower."""
    m = np.diag([mass_upper, mass_lower])
    k = np.array([[k_upper, -k_upper], [-k_upper, k_upper + k_lower]])
    c = np.array([[c_upper, -c_upper], [-c_upper, c_upper + c_lower]])
    return m, k, c


def _lowest_frequency(m, k):
    """Closed-form lower root of det(K − ω²M) = 0 for a 2×2 system [Hz]."""
    a = m[0, 0] * m[1, 1]
    b = -(k[0, 0] * m[1, 1] + k[1, 1] * m[0, 0])
    c = k[0, 0] * k[1, 1] - k[0, 1] * k[1, 0]
    w2 = (-b - np.sqrt(b * b - 4 * a * c)) / (2 * a)
    return float(np.sqrt(w2) / (2 * np.pi))


def _hand_bounce(p):
    """Car body on 4 secondary springs over the two bogies on 8 primary springs."""
    return _two_stage(p.car_mass, 2 * p.bogie_mass, 4 * p.secondary_kz, 8 * p.primary_kz,
                      4 * p.secondary_cz, 8 * p.primary_cz)


def _mode(params, name):
    return next(m for m in suspension_modes(params) if m.name == name)


def test_bounce_and_pitch_match_the_hand_calculation(params):
    """Acceptance: bounce = two-stage model (car body, both bogies, secondary 4·k2, primary
    8·k1); pitch = car-body pitch I_y with the bogies' antisymmetric bounce (arm 9 m).

    Bounce is decoupled from every other coordinate by the fore–aft and left–right symmetry
    of the level vehicle, so the 18-DOF eigenvalue equals the two-stage root to round-off
    (measured 1e-13 relative; asserted 1e-9). Pitch carries the weak pitch–longitudinal
    coupling of the secondary springs' height and the preload's geometric stiffness, which
    the hand model leaves out: measured +0.155 %, asserted within 0.5 % (a wrong arm, spring
    count or inertia moves it by several per cent)."""
    m, k, _ = _hand_bounce(params)
    bounce = _lowest_frequency(m, k)
    a = params.bogie_semi_spacing
    k2, k1 = 4 * params.secondary_kz, 8 * params.primary_kz
    m_p = np.diag([params.car_inertia_y, 2 * params.bogie_mass])
    k_p = np.array([[k2 * a * a, -k2 * a], [-k2 * a, k1 + k2]])
    pitch = _lowest_frequency(m_p, k_p)
    assert _mode(params, "car-body bounce").frequency_hz == pytest.approx(bounce, rel=1e-9)
    assert _mode(params, "car-body pitch").frequency_hz == pytest.approx(pitch, rel=5e-3)


def _car_bounce_amplitude(model, frequency, amplitude=1e-3, h=0.01, duration=8.0):
    """Steady car-body bounce amplitude under in-phase rail motion u_z = A·sin(ωt)."""
    state = model.equilibrium_state()
    iz = model.dof_names.index("car.z")
    z0 = state.q[iz]
    w = 2 * np.pi * frequency
    n = round(duration / h)
    t = np.arange(1, n + 1) * h
    z = np.empty(n)
    for k in range(n):
        u, v, a = (np.zeros((8, 2)) for _ in range(3))
        u[:, 1] = amplitude * np.sin(w * t[k])
        v[:, 1] = amplitude * w * np.cos(w * t[k])
        a[:, 1] = -amplitude * w * w * np.sin(w * t[k])
        state, _ = model.step(state, h, RailKinematics(u, v, a))
        z[k] = state.q[iz] - z0
    last = t > duration - 2 / frequency
    basis = np.column_stack([np.sin(w * t[last]), np.cos(w * t[last]), np.ones(last.sum())])
    coef = np.linalg.lstsq(basis, z[last], rcond=None)[0]
    return float(np.hypot(coef[0], coef[1]))


def test_harmonic_rail_motion_resonates_at_the_bounce_frequency(params):
    """Rail motion of 1 mm at 0.6, 1 and 1.6 × the bounce frequency (8 s, h = 10 ms, rigid
    contact with the rail's displacement, velocity and acceleration as inputs): the car body's
    amplitude ratio equals the damped two-stage transmissibility within 1 % (BDF2 at
    ωh ≤ 0.09 loses < 1 % amplitude: its amplitude error grows as (ωh)², measured +0.07 %,
    −0.12 % and −0.72 % at the three frequencies) and peaks at the bounce frequency."""
    line = Alignment.circular(np.inf, 3000.0).track(0.0)
    model = VehicleModel(params, line, 120 / 3.6, 100.0)
    f_b = _mode(params, "car-body bounce").frequency_hz
    m, k, c = _hand_bounce(params)
    ratios = []
    for factor in (0.6, 1.0, 1.6):
        w = 2 * np.pi * factor * f_b
        base = np.array([0.0, k[1, 1] - k[0, 0] + 1j * w * (c[1, 1] - c[0, 0])])
        expected = abs(np.linalg.solve(-w * w * m + 1j * w * c + k, base)[0])
        got = _car_bounce_amplitude(model, factor * f_b) / 1e-3
        assert got == pytest.approx(expected, rel=0.01)
        ratios.append(got)
    assert ratios[1] > ratios[0] and ratios[1] > ratios[2]


def test_vehicle_info_json_reports_38_dof(capsys):
    """Acceptance: ``cosim vehicle-info --json`` reports 38 DOF, the mass summary, the
    static wheel loads (weight/8 each) and named modes."""
    assert main(["vehicle-info", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["dof"] == 38
    assert info["mass_kg"]["total"] == pytest.approx(58000.0)
    np.testing.assert_allclose(info["static_wheel_loads_N"], 58000.0 * 9.81 / 8, rtol=1e-9)
    names = {m["name"] for m in info["modes"]}
    assert {"car-body bounce", "car-body pitch", "car-body yaw"} <= names
    assert any(n.startswith("car-body lateral") for n in names)
    assert any(n.startswith("car-body roll") for n in names)


def test_running_vehicle_is_stable_on_straight_track(params):
    """Linearised at 120 km/h on straight rigid track (creep forces as dampers f/v), every
    eigenvalue has a negative real part (no hunting; the most lightly damped modes decay at
    about −0.15 1/s), and the straight-track 10 s run above shows the same."""
    from vehicle_fmu.modes import running_eigenvalues

    line = Alignment.circular(np.inf, 3000.0).track(0.0)
    eig, _ = running_eigenvalues(VehicleModel(params, line, 120 / 3.6, 100.0))
    assert np.max(eig.real) < -0.05
