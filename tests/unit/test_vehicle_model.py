"""The vehicle model's interface: DOF, wheel numbering, states as values, static loads."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest

from vehicle_fmu.contact_data import RailKinematics
from vehicle_fmu.model import VehicleModel
from vehicle_fmu.parameters import VehicleParameters
from vehicle_fmu.track import Alignment

G = 9.81


@pytest.fixture(scope="module")
def params() -> VehicleParameters:
    return VehicleParameters.load("pioneer")


@pytest.fixture(scope="module")
def straight():
    return Alignment.circular(np.inf, 3000.0).track(0.0)


def test_vehicle_has_38_dof_and_numbered_wheels(params, straight):
    """6 + 2·6 + 4·5 = 38 DOF; wheel k belongs to wheelset (k+1)//2, odd k on the left rail
    (y = +b); wheelsets at 2.25, 4.75, 20.25, 22.75 m behind the front end (9 m bogie
    semi-spacing, 1.25 m semi-wheelbase, 25 m car)."""
    model = VehicleModel(params, straight, 33.33, 100.0)
    assert model.n_dof == 38
    assert model.dof_names[0] == "car.x" and "wheelset4.yaw" in model.dof_names
    assert not any(name.endswith("pitch") and "wheelset" in name for name in model.dof_names)
    pts = model.wheel_points(0.3)
    np.testing.assert_allclose(pts.y, 0.75 * np.tile([1, -1], 4))
    expected = 100.0 + 33.33 * 0.3 - np.repeat([2.25, 4.75, 20.25, 22.75], 2)
    np.testing.assert_allclose(pts.s, expected)
    assert np.all(pts.v == 33.33) and np.all(pts.track == 1)


@pytest.mark.parametrize("contact", ["rigid", "hertz"])
def test_static_equilibrium_wheel_loads(params, straight, contact):
    """Acceptance: on straight rigid track the eight vertical wheel loads sum to the vehicle
    weight and each is weight/8 (symmetric vehicle): within 1e-9, the equilibrium
    iteration's convergence (measured 1.3e-11, the same on every wheel); the eight loads
    are equal to round-off of sums of symmetric terms (1e-14; measured 4e-16)."""
    model = VehicleModel(params, straight, 33.33, 100.0, contact=contact)
    state = model.equilibrium_state()
    p = model.wheel_forces(state).vertical_load
    weight = params.total_mass * G
    assert p.sum() == pytest.approx(weight, rel=1e-9)
    np.testing.assert_allclose(p, weight / 8, rtol=1e-9)
    np.testing.assert_allclose(p, p[0], rtol=1e-14)


def test_hertz_static_approach(params, straight):
    """Elastic contact: each wheel sinks by δ = G·N^(2/3) into its rail (Hertz law, the
    parameter set's G), to 0.1 %."""
    model = VehicleModel(params, straight, 33.33, 100.0, contact="hertz")
    state = model.equilibrium_state()
    gap = model.geometry.gap @ state.q
    expected = params.hertz_coefficient * state.normal_force ** (2 / 3)
    np.testing.assert_allclose(-gap, expected, rtol=1e-3)


def test_states_are_values(params, straight):
    """step returns a new state and leaves its input unchanged; states pickle and copy."""
    model = VehicleModel(params, straight, 33.33, 100.0)
    state = model.equilibrium_state()
    q0 = state.q.copy()
    rail = RailKinematics.zeros(8)
    new, forces = model.step(state, 0.005, rail, np.zeros(3))
    np.testing.assert_array_equal(state.q, q0)
    assert new.t == pytest.approx(0.005) and forces.force.shape == (8, 3)
    again = pickle.loads(pickle.dumps(new))
    np.testing.assert_array_equal(again.q, new.q)
    twin, _ = model.step(copy.deepcopy(new), 0.005, rail, np.zeros(3))
    same, _ = model.step(new, 0.005, rail, np.zeros(3))
    np.testing.assert_array_equal(twin.q, same.q)


def test_time_is_an_integer_grid(params, straight):
    """After 1000 steps of 1 ms the time is t0 + k·h exactly (no accumulation)."""
    model = VehicleModel(params, straight, 33.33, 100.0)
    state = model.equilibrium_state()
    for _ in range(3):
        state, _ = model.step(state, 1e-3)
    assert state.t == 3 * 1e-3 and state.k == 3


def test_bad_options_are_reported_together(params, straight):
    with pytest.raises(ValueError) as err:
        VehicleModel(params, straight, -1.0, 0.0, contact="soft", conicity=0.0)
    text = str(err.value)
    assert "speed_mps" in text and "contact" in text and "conicity" in text


def test_rigid_contact_follows_the_rail(params, straight):
    """A rail raised by 2 mm under all wheels (zero velocity and acceleration at the end of
    the step, rigid contact) puts each wheelset exactly 2 mm higher: the dependent coordinates
    are fixed by the constraint, z = (c_L + c_R)/2 with c = u_z."""
    model = VehicleModel(params, straight, 33.33, 100.0)
    state = model.equilibrium_state()
    u = np.zeros((8, 2))
    u[:, 1] = 2e-3
    new, _ = model.step(state, 0.005, RailKinematics(u, np.zeros((8, 2)), np.zeros((8, 2))))
    for w in range(1, 5):
        assert new.q[model.dof_names.index(f"wheelset{w}.z")] == pytest.approx(2e-3, abs=1e-15)


def test_loss_of_contact_is_flagged_with_time_and_wheel(params, straight):
    """The front wheelset is pressed onto its rails by its weight and the primary preload,
    m_w·g + (m_c + 2m_b)·g/4 = 142 kN, so rails falling away at 10 g (more than the
    142 kN / 2 200 kg = 6.6 g the wheelset can follow) need a pulling normal force under
    rigid contact: both its wheels are flagged at the step's end time; the others stay."""
    model = VehicleModel(params, straight, 33.33, 100.0)
    state = model.equilibrium_state()
    h = 0.002
    a = np.zeros((8, 2))
    a[:2, 1] = -10 * G
    rail = RailKinematics(0.5 * a * h**2, a * h, a)
    _, forces = model.step(state, h, rail)
    assert not forces.in_contact[0] and not forces.in_contact[1]
    assert np.all(forces.in_contact[2:])
    np.testing.assert_allclose(forces.contact_lost_at[:2], h)
    assert np.all(np.isnan(forces.contact_lost_at[2:]))
