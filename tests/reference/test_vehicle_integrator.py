"""The implicit integrator: order of accuracy, and elastic against rigid contact."""

from __future__ import annotations

import numpy as np
import pytest

from vehicle_fmu.contact_data import RailKinematics
from vehicle_fmu.model import VehicleModel
from vehicle_fmu.parameters import VehicleParameters
from vehicle_fmu.track import Alignment


@pytest.fixture(scope="module")
def params() -> VehicleParameters:
    return VehicleParameters.load("pioneer")


@pytest.fixture(scope="module")
def straight():
    return Alignment.circular(np.inf, 3000.0).track(0.0)


def _released_bounce(model, h, duration=1.0):
    """Car body released 10 mm above its static position, at rest: car z after ``duration``."""
    iz = model.dof_names.index("car.z")
    q = np.zeros(model.n_dof)
    q[iz] = 0.01
    state = model.initial_state(q)
    for _ in range(round(duration / h)):
        state, _ = model.step(state, h)
    return state.q[iz]


def test_bdf2_converges_at_second_order(params, straight):
    """Errors at h = 20, 10, 5 ms against h = 1.25 ms fall with slope 2 ± 0.3 in log–log
    (BDF2; the single backward-Euler start step adds only an O(h²) error)."""
    model = VehicleModel(params, straight, 120 / 3.6, 100.0)
    reference = _released_bounce(model, 0.00125)
    steps = np.array([0.02, 0.01, 0.005])
    errors = np.array([abs(_released_bounce(model, h) - reference) for h in steps])
    slope = np.polyfit(np.log(steps), np.log(errors), 1)[0]
    assert slope == pytest.approx(2.0, abs=0.3)


def _rail_response(model, h, duration=0.3, frequency=5.0, amplitude=1e-3):
    state = model.equilibrium_state()
    w = 2 * np.pi * frequency
    ib = model.dof_names.index("bogie1.z")
    out = []
    for k in range(1, round(duration / h) + 1):
        t = k * h
        u, v, a = (np.zeros((8, 2)) for _ in range(3))
        u[:, 1] = amplitude * (1 - np.cos(w * t))
        v[:, 1] = amplitude * w * np.sin(w * t)
        a[:, 1] = amplitude * w * w * np.cos(w * t)
        state, forces = model.step(state, h, RailKinematics(u, v, a))
        if t > 0.1:
            out.append((state.q[ib], forces.vertical_load.sum()))
    return np.array(out)


@pytest.mark.parametrize("h", [0.001, 0.005])
def test_hertz_contact_follows_rigid_contact(params, straight, h):
    """Under 5 Hz rail motion u = A(1 − cos ωt), A = 1 mm (starting at rest; the rail's jump in
    acceleration at t = 0 excites the wheelset's 167 Hz bounce on its contact springs,
    docs/vehicle.md, which BDF2 damps within 0.1 s instead of ringing), the Hertzian contact
    (tangent stiffness 1.21e9 N/m at the static load, about 1 200 times the primary spring's
    per axle box) gives the same bogie bounce (up to its constant static
    approach) and total wheel load as rigid contact within 1 % of their ranges, at h = 1 and
    5 ms."""
    rigid = _rail_response(VehicleModel(params, straight, 120 / 3.6, 100.0), h)
    hertz = _rail_response(VehicleModel(params, straight, 120 / 3.6, 100.0, contact="hertz"), h)
    offset = np.mean(hertz[:, 0] - rigid[:, 0])
    approach = params.hertz_coefficient * (params.total_mass * 9.81 / 8) ** (2 / 3)
    # the static Hertz approach G·P^(2/3): the mean over the window differs from it by the
    # curvature of P^(2/3) under the 5 Hz load swing, measured 0.10 % (h = 1 ms) and 0.15 %
    # (5 ms); 0.5 % holds while a wrong exponent or coefficient (percent level) fails
    assert offset == pytest.approx(-approach, rel=5e-3)
    hertz[:, 0] -= offset
    for col in range(2):
        span = np.ptp(rigid[:, col])
        assert np.max(np.abs(hertz[:, col] - rigid[:, col])) < 0.01 * span
